//! The four panels of paper Fig. 3: feature-space and joint-space reconstruction error against
//! the number of dimensions, on training and held-out clips, one curve per method: the mean
//! over folds with a ±1 sd band (no band for a single split).

use std::path::Path;

use plotters::prelude::*;

use super::{FONT, PALETTE, PlotError, register_fonts, save_png};
use crate::analysis::{CurveSummary, MeanSd, Split};

const WIDTH: u32 = 1200;
const HEIGHT: u32 = 900;

/// Draws the summarized error curves of `rows` into a PNG at `path`. `units` labels the joint-space axis
/// (e.g. `"cm"`); `scale` multiplies joint-space errors (file units to `units`).
pub fn error_curves_png(
    rows: &[CurveSummary],
    title: &str,
    units: &str,
    scale: f64,
    path: &Path,
) -> Result<(), PlotError> {
    if rows.is_empty() {
        return Err(PlotError::Empty("no error rows"));
    }
    register_fonts();
    let mut methods: Vec<(&str, &str)> = Vec::new();
    for r in rows {
        if !methods.iter().any(|(n, _)| *n == r.name) {
            methods.push((r.name, r.label));
        }
    }
    let max_dims = rows.iter().map(|r| r.dims).max().unwrap_or(1) as f64;
    let mut rgb = vec![255u8; (WIDTH * HEIGHT * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE)?;
        let (header, body) = root.split_vertically(40);
        header.titled(title, (FONT, 26))?;
        let panels = body.split_evenly((2, 2));
        let specs = [
            (Split::Train, false, "feature space, training clips"),
            (Split::Test, false, "feature space, held-out clips"),
            (Split::Train, true, "joint space, training clips"),
            (Split::Test, true, "joint space, held-out clips"),
        ];
        for (area, (split, joint, caption)) in panels.iter().zip(specs) {
            let value = |r: &CurveSummary| -> MeanSd {
                if joint {
                    MeanSd {
                        mean: r.euclidean_error.mean * scale,
                        sd: r.euclidean_error.sd * scale,
                    }
                } else {
                    r.feature_error
                }
            };
            let mine: Vec<&CurveSummary> = rows.iter().filter(|r| r.split == split).collect();
            let y_max = mine
                .iter()
                .map(|r| value(r).mean + value(r).sd)
                .fold(0.0f64, f64::max);
            let mut chart = ChartBuilder::on(area)
                .caption(caption, (FONT, 20))
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(64)
                .build_cartesian_2d(1.0..max_dims.max(2.0), 0.0..(y_max * 1.05).max(1e-12))?;
            let y_desc = if joint {
                format!("mean joint distance ({units})")
            } else {
                "mean feature distance".to_string()
            };
            chart
                .configure_mesh()
                .x_desc("latent dimensions")
                .y_desc(y_desc)
                .label_style((FONT, 14))
                .draw()?;
            if mine.is_empty() {
                continue;
            }
            for (i, (name, label)) in methods.iter().enumerate() {
                let color = PALETTE[i % PALETTE.len()];
                let values: Vec<(f64, MeanSd)> = mine
                    .iter()
                    .filter(|r| r.name == *name)
                    .map(|r| (r.dims as f64, value(r)))
                    .collect();
                if values.iter().any(|(_, v)| v.sd > 0.0) {
                    // The ±1 sd band: upper edge left to right, lower edge back.
                    let band: Vec<(f64, f64)> = values
                        .iter()
                        .map(|(x, v)| (*x, v.mean + v.sd))
                        .chain(
                            values
                                .iter()
                                .rev()
                                .map(|(x, v)| (*x, (v.mean - v.sd).max(0.0))),
                        )
                        .collect();
                    chart.draw_series(std::iter::once(Polygon::new(band, color.mix(0.18))))?;
                }
                let points: Vec<(f64, f64)> = values.iter().map(|(x, v)| (*x, v.mean)).collect();
                chart
                    .draw_series(LineSeries::new(points.clone(), color.stroke_width(2)))?
                    .label(*label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2))
                    });
                chart.draw_series(
                    points
                        .into_iter()
                        .map(|p| Circle::new(p, 3, color.filled())),
                )?;
            }
            chart
                .configure_series_labels()
                .label_font((FONT, 15))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()?;
        }
        root.present()?;
    }
    save_png(path, rgb, WIDTH, HEIGHT)
}
