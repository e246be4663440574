//! The methods the panels offer, and their colours in the plots.

use crate::reduce::Method;

/// The methods the GUI offers: FPCA, normalized FPCA, SFPCA (the eq. 7 optimum), plain PCA.
pub const METHODS: [Method; 4] = Method::ALL;

/// Every method the curves can show: [`METHODS`], then the DP-BGPLVM.
pub const CURVE_METHODS: [Method; 5] = [
    METHODS[0],
    METHODS[1],
    METHODS[2],
    METHODS[3],
    Method::Gplvm,
];

/// One colour per method of [`CURVE_METHODS`] (the linear ones first, as [`METHODS`]).
pub const METHOD_COLORS: [egui::Color32; 5] = [
    egui::Color32::from_rgb(90, 170, 255),
    egui::Color32::from_rgb(255, 160, 60),
    egui::Color32::from_rgb(110, 220, 120),
    egui::Color32::from_rgb(200, 130, 230),
    egui::Color32::from_rgb(240, 90, 110),
];
