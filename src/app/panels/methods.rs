//! The methods the panels offer (their colours: [`crate::app::scene::method_color`]).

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
