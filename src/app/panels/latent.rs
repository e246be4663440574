//! The latent panel: one t-SNE scatter per method (Fig. 4) coloured by k-means label; hover
//! names the clip, click selects it; the structure scores per method.

use egui_plot::{Plot, PlotPoint, Points};

use crate::app::jobs::JobKind;
use crate::app::scene::ACTOR_COLORS;
use crate::app::state::AppState;
use crate::app::state::Command;

/// Screen positions of the points drawn last frame (method index, clip, position), so
/// clicks can be resolved and tests can find points.
#[derive(Clone, Debug, Default)]
pub struct ScatterHits {
    pub points: Vec<(usize, usize, egui::Pos2)>,
    /// Each map's plot area.
    pub rects: Vec<egui::Rect>,
}

/// Maps per row: a 2 × 2 grid of four maps that grows with the panel.
const MAPS_PER_ROW: usize = 2;

pub fn ui(ui: &mut egui::Ui, state: &AppState, hits: &mut ScatterHits, out: &mut Vec<Command>) {
    hits.points.clear();
    hits.rects.clear();
    let dims = state.models().dims();
    ui.horizontal(|ui| {
        let busy = state.latent().running().is_some();
        if ui
            .add_enabled(
                !busy && state.data().db().is_some(),
                egui::Button::new("Compute latent maps"),
            )
            .on_hover_text("k-means++ labels, then t-SNE of FPCA, normalized FPCA and SFPCA scores")
            .clicked()
        {
            out.push(Command::ComputeLatent);
        }
        ui.label(format!("{dims} dims, 3 clusters, perplexity 30"));
    });
    if let Some(job) = state.latent().running() {
        super::job_row(ui, &job.progress, None, JobKind::Latent, out);
    }
    let Some(report) = state.latent().get(state.data().primitive_index(), dims) else {
        return;
    };
    let names = state
        .current_primitive()
        .map(|p| p.clips.iter().map(|c| c.name.clone()).collect::<Vec<_>>())
        .unwrap_or_default();
    let per_row = MAPS_PER_ROW.min(report.maps.len()).max(1);
    let gap = ui.spacing().item_spacing.x;
    let label_height = 2.0 * ui.text_style_height(&egui::TextStyle::Body);
    let rows = report.maps.len().div_ceil(per_row).max(1) as f32;
    // Square maps as wide as the panel allows, and no taller than its height.
    let by_width = (ui.available_width() - gap * (per_row as f32 - 1.0)) / per_row as f32;
    let by_height = (ui.available_height() - rows * (label_height + gap)) / rows;
    let width = by_width.min(by_height.max(140.0)).max(100.0);
    let mut clicked = None;
    let selected = state.data().selected();
    egui::Grid::new("latent maps")
        .num_columns(per_row)
        .spacing([gap, gap])
        .show(ui, |ui| {
            for (m, map) in report.maps.iter().enumerate() {
                if m > 0 && m % per_row == 0 {
                    ui.end_row();
                }
                ui.vertical(|ui| {
                    ui.set_max_width(width);
                    ui.label(format!(
                        "{}: k-NN {:.2}, trust {:.2}",
                        map.method.label(),
                        map.knn_agreement,
                        map.trustworthiness
                    ));
                    let response = Plot::new(("latent", m))
                        .width(width)
                        .height(width)
                        .show_axes(false)
                        .data_aspect(1.0)
                        .allow_scroll(false)
                        .label_formatter(|hover| {
                            let p = match hover {
                                egui_plot::HoverPosition::NearDataPoint { position, .. } => {
                                    *position
                                }
                                egui_plot::HoverPosition::Elsewhere { position } => *position,
                            };
                            nearest(&map.embedding, &p).and_then(|i| names.get(i).cloned())
                        })
                        .show(ui, |plot| {
                            for label in 0..=report.labels.iter().copied().max().unwrap_or(0) {
                                let pts: Vec<[f64; 2]> = map
                                    .embedding
                                    .iter()
                                    .zip(&report.labels)
                                    .filter(|(_, l)| **l == label)
                                    .map(|(e, _)| *e)
                                    .collect();
                                plot.points(
                                    Points::new(format!("cluster {label}"), pts)
                                        .radius(3.0)
                                        .color(ACTOR_COLORS[label % ACTOR_COLORS.len()]),
                                );
                            }
                            let selected: Vec<[f64; 2]> = selected
                                .iter()
                                .filter_map(|&i| map.embedding.get(i).copied())
                                .collect();
                            plot.points(
                                Points::new("selected", selected)
                                    .radius(6.0)
                                    .filled(false)
                                    .color(egui::Color32::WHITE),
                            );
                        });
                    let screen: Vec<egui::Pos2> = map
                        .embedding
                        .iter()
                        .map(|e| {
                            response
                                .transform
                                .position_from_point(&PlotPoint::new(e[0], e[1]))
                        })
                        .collect();
                    if response.response.clicked()
                        && let Some(at) = response.response.interact_pointer_pos()
                    {
                        // The nearest point on screen, if within a few pixels.
                        clicked = screen
                            .iter()
                            .enumerate()
                            .map(|(i, p)| (i, p.distance(at)))
                            .filter(|(_, d)| *d < 12.0)
                            .min_by(|a, b| a.1.total_cmp(&b.1))
                            .map(|(i, _)| i);
                    }
                    hits.rects.push(response.response.rect);
                    hits.points
                        .extend(screen.into_iter().enumerate().map(|(i, p)| (m, i, p)));
                });
            }
        });
    if let Some(i) = clicked {
        out.push(Command::SelectClip {
            clip: i,
            add: false,
        });
        out.push(Command::PlayFromStart);
    }
}

fn nearest(points: &[[f64; 2]], p: &PlotPoint) -> Option<usize> {
    points
        .iter()
        .enumerate()
        .min_by(|a, b| {
            let da = (a.1[0] - p.x).powi(2) + (a.1[1] - p.y).powi(2);
            let db = (b.1[0] - p.x).powi(2) + (b.1[1] - p.y).powi(2);
            da.total_cmp(&db)
        })
        .map(|(i, _)| i)
}
