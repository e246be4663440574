//! Paper Fig. 4: one t-SNE map per method, clips coloured by label, with the structure scores
//! in each panel's caption.

use std::path::Path;

use plotters::prelude::*;

use super::{FONT, PALETTE, PlotError, register_fonts, save_png};
use crate::analysis::LatentReport;

const PANEL: u32 = 520;
const HEADER: u32 = 44;

/// Draws the latent maps of `report` side by side into a PNG at `path`.
pub fn latent_maps_png(report: &LatentReport, title: &str, path: &Path) -> Result<(), PlotError> {
    if report.maps.is_empty() {
        return Err(PlotError::Empty("no latent maps"));
    }
    register_fonts();
    let width = PANEL * report.maps.len() as u32;
    let height = PANEL + HEADER;
    let mut rgb = vec![255u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
        root.fill(&WHITE)?;
        let (header, body) = root.split_vertically(HEADER);
        header.titled(title, (FONT, 24))?;
        let panels = body.split_evenly((1, report.maps.len()));
        for (area, map) in panels.iter().zip(&report.maps) {
            let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for [x, y] in &map.embedding {
                x0 = x0.min(*x);
                x1 = x1.max(*x);
                y0 = y0.min(*y);
                y1 = y1.max(*y);
            }
            let pad = |a: f64, b: f64| ((b - a) * 0.05).max(1e-9);
            let (px, py) = (pad(x0, x1), pad(y0, y1));
            let caption = format!(
                "{} ({} dims): kNN {:.2}, trust {:.2}",
                map.method.label(),
                map.dims,
                map.knn_agreement,
                map.trustworthiness
            );
            let mut chart = ChartBuilder::on(area)
                .caption(caption, (FONT, 18))
                .margin(14)
                .x_label_area_size(24)
                .y_label_area_size(36)
                .build_cartesian_2d((x0 - px)..(x1 + px), (y0 - py)..(y1 + py))?;
            chart
                .configure_mesh()
                .disable_mesh()
                .label_style((FONT, 12))
                .draw()?;
            chart.draw_series(map.embedding.iter().zip(&report.labels).map(|([x, y], l)| {
                Circle::new((*x, *y), 4, PALETTE[l % PALETTE.len()].filled())
            }))?;
        }
        root.present()?;
    }
    save_png(path, rgb, width, height)
}
