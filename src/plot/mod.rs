//! PNG figures drawn with `plotters`: the error curves of paper Fig. 3 and the latent maps of
//! Fig. 4. Fonts come from egui's bundled set, so nothing depends on system fonts.

mod curves;
mod latent;

pub use curves::error_curves_png;
pub use latent::latent_maps_png;

use std::path::Path;
use std::sync::Once;

/// Why a figure could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("drawing failed: {0}")]
    Draw(String),
    #[error("PNG encoding failed: {0}")]
    Encode(String),
    #[error("{}: {source}", path.display())]
    Io {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    #[error("nothing to plot: {0}")]
    Empty(&'static str),
}

impl<E: std::error::Error + Send + Sync> From<plotters::drawing::DrawingAreaErrorKind<E>>
    for PlotError
{
    fn from(e: plotters::drawing::DrawingAreaErrorKind<E>) -> PlotError {
        PlotError::Draw(e.to_string())
    }
}

/// The font family name registered for all figures.
pub(crate) const FONT: &str = "sans-serif";

pub(crate) fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for style in [
            plotters::style::FontStyle::Normal,
            plotters::style::FontStyle::Bold,
        ] {
            // The bundled font is a valid TTF; a failure would only mean text is missing.
            let _ = plotters::style::register_font(FONT, style, epaint_default_fonts::UBUNTU_LIGHT);
        }
    });
}

/// Distinct colours for series (methods, clusters).
pub(crate) const PALETTE: [plotters::style::RGBColor; 8] = [
    plotters::style::RGBColor(31, 119, 180),
    plotters::style::RGBColor(255, 127, 14),
    plotters::style::RGBColor(44, 160, 44),
    plotters::style::RGBColor(214, 39, 40),
    plotters::style::RGBColor(148, 103, 189),
    plotters::style::RGBColor(140, 86, 75),
    plotters::style::RGBColor(227, 119, 194),
    plotters::style::RGBColor(23, 190, 207),
];

/// Encodes an RGB buffer as PNG and writes it atomically.
pub(crate) fn save_png(
    path: &Path,
    rgb: Vec<u8>,
    width: u32,
    height: u32,
) -> Result<(), PlotError> {
    let image = image::RgbImage::from_raw(width, height, rgb)
        .ok_or_else(|| PlotError::Encode("buffer size does not match the image".into()))?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut bytes, image::ImageFormat::Png)
        .map_err(|e| PlotError::Encode(e.to_string()))?;
    crate::fsio::write_atomic(path, bytes.get_ref()).map_err(|source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    })
}
