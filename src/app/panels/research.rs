//! The researcher's views of the model shown: its feature weights beside the normalization
//! weights, explained variance per component of each method, and the mixture's BIC / AIC.
//! Everything drawn here was computed by the build job ([`crate::app::state::ModelInsight`]).

use egui_plot::{Bar, BarChart, Legend, Line, Plot, PlotPoints, Points};

use crate::app::state::AppState;
use crate::motion::features::Feature;
use crate::reduce::{Method, WeightSource};

use super::methods::METHODS;
use crate::app::scene::method_color;

/// `log10(w / geometric mean of w)`: PCA of `W Y` does not change when every weight is scaled
/// alike, so only these ratios matter.
fn relative_log_weights(w: &[f64]) -> Vec<f64> {
    let mean_log = w.iter().map(|v| v.max(1e-300).log10()).sum::<f64>() / w.len().max(1) as f64;
    w.iter().map(|v| v.max(1e-300).log10() - mean_log).collect()
}

/// Feature dimension `i` of a skeleton of joints `names`: (group, label). Group 0 is the root
/// translation, group 1 + j joint j's quaternion.
fn feature_label(i: usize, names: &[String]) -> (usize, String) {
    match Feature::of(i) {
        Feature::Root { axis } => (0, format!("root translation {}", ["x", "y", "z"][axis])),
        Feature::Quat { joint, component } => {
            let c = ["w", "x", "y", "z"][component];
            let name = names.get(joint).map_or("?", String::as_str);
            (1 + joint, format!("{name} q{c}"))
        }
    }
}

/// The SFPCA weights of the model shown beside the normalization weights, grouped by joint.
pub fn weights(ui: &mut egui::Ui, state: &AppState) {
    let (Some(model), Some(insight)) = (
        state.current_model(),
        state.models().insight(&state.model_key()),
    ) else {
        ui.label("Build a model to see its weights.");
        return;
    };
    let Some(w) = model.reduction.weights() else {
        ui.label("This reduction has no feature weights.");
        return;
    };
    let source = model.reduction.weight_source();
    ui.label(match source {
        WeightSource::Fixed => format!(
            "{} uses fixed weights; build SFPCA to see optimized ones.",
            model.reduction.label()
        ),
        _ => format!(
            "{} weights: {} ({} iterations from the {} weights).",
            model.reduction.label(),
            source.name(),
            model.sfpca_report().map_or(0, |r| r.iterations),
            model.sfpca_report().map_or("-", |r| r.start.name()),
        ),
    });
    ui.label(
        "log10 of each weight over its set's geometric mean (only ratios matter); root \
         translation (x, y, z) first, then each joint's quaternion as 4 bars, w, x, y, z from \
         the top (hover a bar for its name)",
    );
    let names: Vec<String> = model
        .skeleton
        .joints
        .iter()
        .map(|j| j.name.clone())
        .collect();
    let series = [
        (
            format!("{} ({})", model.reduction.label(), source.name()),
            relative_log_weights(w),
            method_color(Method::Sfpca),
            -0.2,
        ),
        (
            "normalization".to_string(),
            relative_log_weights(&insight.normalization_weights),
            method_color(Method::Nfpca),
            0.2,
        ),
    ];
    // One row of bars per feature, top to bottom: 3 rows for the root translation, then 4 per
    // joint, one empty row between groups; each group named on the axis at its centre.
    let groups = 1 + names.len();
    let group_label = |g: usize| {
        if g == 0 {
            "root translation".to_string()
        } else {
            names.get(g - 1).cloned().unwrap_or_default()
        }
    };
    let row_height = 5.0;
    // Joint names on the axis, every group's centre marked; the axis shows labels 10 points
    // apart (egui_plot's default wants 20), one per group.
    let y_axis = egui_plot::AxisHints::new_y()
        .label_spacing(10.0..=12.0)
        .formatter(move |mark, _| {
            let g = (0..groups).find(|&g| (group_centre(g) + mark.value).abs() < 1e-6);
            g.map(&group_label).unwrap_or_default()
        });
    Plot::new("weights")
        .height((groups as f32 * 5.0 * row_height).clamp(200.0, 700.0))
        .legend(Legend::default().position(egui_plot::Corner::LeftBottom))
        .x_axis_label("log10 relative weight")
        .allow_scroll(false)
        .show_grid([true, false])
        .custom_y_axes(vec![y_axis])
        .y_grid_spacer(move |_| {
            (0..groups)
                .map(|g| egui_plot::GridMark {
                    value: -group_centre(g),
                    step_size: 5.0,
                })
                .collect()
        })
        .show(ui, |plot| {
            for (name, values, color, offset) in series {
                let bars = values
                    .iter()
                    .enumerate()
                    .map(|(i, v)| {
                        let (_, label) = feature_label(i, &names);
                        Bar::new(-(feature_slot(i) as f64 + offset), *v)
                            .width(0.4)
                            .name(label)
                    })
                    .collect();
                plot.bar_chart(BarChart::new(name, bars).color(color).horizontal());
            }
        });
}

/// The row of feature `i` in the weights chart: 3 rows for the root translation, then 4 per
/// joint with one empty row between groups.
fn feature_slot(i: usize) -> usize {
    match Feature::of(i) {
        Feature::Root { axis } => axis,
        Feature::Quat { joint, component } => 4 + 5 * joint + component,
    }
}

/// The centre row of group `g` (0 the root translation, 1 + j joint j).
fn group_centre(g: usize) -> f64 {
    if g == 0 {
        1.0
    } else {
        4.0 + 5.0 * (g - 1) as f64 + 1.5
    }
}

/// Explained-variance ratio per latent dimension, one curve per method.
pub fn explained_variance(ui: &mut egui::Ui, state: &AppState) {
    let Some(insight) = state.models().insight(&state.model_key()) else {
        ui.label("Build a model to see the explained variance of each method at its dims.");
        return;
    };
    let missing: Vec<&str> = METHODS
        .iter()
        .filter(|m| !insight.explained.iter().any(|(e, _)| e == *m))
        .map(|m| m.label())
        .collect();
    for (method, ratios) in &insight.explained {
        ui.label(format!(
            "{}: {:.1} % in {} dims (first {:.1} %)",
            method.label(),
            100.0 * ratios.iter().sum::<f64>(),
            ratios.len(),
            100.0 * ratios.first().copied().unwrap_or(0.0)
        ));
    }
    if !missing.is_empty() {
        ui.label(format!("not shown (build them): {}", missing.join(", ")));
    }
    Plot::new("explained")
        .height((ui.available_height() - 10.0).clamp(160.0, 360.0))
        .legend(Legend::default())
        .x_axis_label("component")
        .y_axis_label("explained variance (%)")
        .show(ui, |plot| {
            for (method, ratios) in &insight.explained {
                let color = method_color(*method);
                let pts: Vec<[f64; 2]> = ratios
                    .iter()
                    .enumerate()
                    .map(|(i, r)| [(i + 1) as f64, 100.0 * r])
                    .collect();
                plot.line(Line::new(method.label(), PlotPoints::from(pts.clone())).color(color));
                plot.points(
                    Points::new(method.label(), PlotPoints::from(pts))
                        .color(color)
                        .radius(3.0),
                );
            }
        });
}

/// The mixture's candidates: mean log-likelihood, BIC and AIC per component count.
pub fn mixture(ui: &mut egui::Ui, state: &AppState) {
    let Some(model) = state.current_model() else {
        ui.label("Build a model to see its mixture.");
        return;
    };
    let chosen = model.gmm.components();
    ui.label(format!(
        "{chosen} components chosen by the lowest BIC over {} training clips in {} latent dims",
        model.num_training_clips(),
        model.latent_dims()
    ));
    egui::Grid::new("bic")
        .striped(true)
        .num_columns(4)
        .show(ui, |ui| {
            for h in ["components", "mean log-likelihood", "BIC", "AIC"] {
                ui.strong(h);
            }
            ui.end_row();
            for s in &model.gmm_scores {
                let text = |t: String| {
                    if s.components == chosen {
                        egui::RichText::new(t).strong()
                    } else {
                        egui::RichText::new(t)
                    }
                };
                ui.label(text(if s.components == chosen {
                    format!("{} (chosen)", s.components)
                } else {
                    s.components.to_string()
                }));
                ui.label(text(format!("{:.3}", s.mean_log_likelihood)));
                ui.label(text(format!("{:.1}", s.bic)));
                ui.label(text(format!("{:.1}", s.aic)));
                ui.end_row();
            }
        });
}
