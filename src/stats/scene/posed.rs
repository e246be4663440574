//! Clips placed where the character stands: a reach (paper eq. 8 with the joint at a target at
//! one time and the first pose continuous with the previous action's) and a stand (continuity
//! only).
//!
//! The constraints sit at canonical times, where the decoded spline curves are affine in the
//! spatial scores, so the gradient is analytic (FK adjoint), as in a walk's steps.

use glam::DVec3;

use crate::motion::{FkScratch, features};
use crate::stats::StatsError;
use crate::stats::affine::AffineCurves;
use crate::stats::model::MotionModel;
use crate::stats::synthesis::best_starts;
use crate::stats::temporal::output_times;
use crate::stats::walk::{minimize_in_box, pullback};

/// The goal of a posed clip, in its local (root-normalized) frame.
pub(crate) struct PosedGoal {
    /// Joint positions wanted at the first frame (continuity), if any.
    pub(crate) first_pose: Option<Vec<DVec3>>,
    /// A joint wanted at a position at a canonical time.
    pub(crate) target: Option<(usize, f64, DVec3)>,
    pub(crate) inv_var_pose: f64,
    pub(crate) inv_var_target: f64,
}

struct PosedEnergy<'a, 'b> {
    curves: &'b AffineCurves<'a>,
    goal: &'b PosedGoal,
}

impl PosedEnergy<'_, '_> {
    /// `−log P(x) − log P(c | x)` of eq. 8 and (when asked) its gradient.
    fn evaluate(&self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        let model = self.curves.model();
        let sk = &model.skeleton;
        let nj = sk.num_joints();
        let (p, d) = self.curves.dims();
        let s = &x[..p];
        let want_grad = grad.is_some();
        let mut g_x = vec![0.0; x.len()];
        let mut energy = if want_grad {
            let lp = model.gmm.log_density_gradient(x, &mut g_x);
            g_x.iter_mut().for_each(|v| *v = -*v);
            -lp
        } else {
            -model.log_likelihood(x)
        };
        let mut scratch = FkScratch::default();
        let mut positions = vec![DVec3::ZERO; nj];
        let mut g_pos = vec![DVec3::ZERO; nj];
        let mut row = vec![0.0; d];
        let mut g_row = vec![0.0; d];
        if let Some(pose) = &self.goal.first_pose {
            self.curves.row_at(0.0, s, &mut row);
            features::frame_positions(sk, &row, &mut positions);
            for j in 0..nj {
                let e = positions[j] - pose[j];
                energy += 0.5 * self.goal.inv_var_pose * e.length_squared();
                g_pos[j] = e * self.goal.inv_var_pose;
            }
            if want_grad {
                g_row.iter_mut().for_each(|v| *v = 0.0);
                pullback(sk, &row, &positions, &g_pos, &mut scratch, &mut g_row);
                self.curves.pullback(0.0, &g_row, &mut g_x[..p]);
            }
        }
        if let Some((joint, tau, target)) = self.goal.target {
            self.curves.row_at(tau, s, &mut row);
            features::frame_positions(sk, &row, &mut positions);
            let e = positions[joint] - target;
            energy += 0.5 * self.goal.inv_var_target * e.length_squared();
            if want_grad {
                g_pos.iter_mut().for_each(|v| *v = DVec3::ZERO);
                g_pos[joint] = e * self.goal.inv_var_target;
                g_row.iter_mut().for_each(|v| *v = 0.0);
                pullback(sk, &row, &positions, &g_pos, &mut scratch, &mut g_row);
                self.curves.pullback(tau, &g_row, &mut g_x[..p]);
            }
        }
        if let Some(g) = grad {
            g.copy_from_slice(&g_x);
        }
        energy
    }
}

/// Search settings of a posed clip.
pub(crate) struct PosedSearch {
    pub(crate) starts: usize,
    pub(crate) optimized_starts: usize,
    pub(crate) max_iterations: usize,
}

/// The eq. 8 MAP latent vector of a posed clip, from the best starting points (or `warm` and
/// the best component mean).
pub(crate) fn solve_posed(
    curves: &AffineCurves<'_>,
    goal: &PosedGoal,
    search: &PosedSearch,
    warm: Option<&[f64]>,
    rng: &mut rand_xoshiro::Xoshiro256PlusPlus,
) -> Result<Vec<f64>, StatsError> {
    let model = curves.model();
    let energy = PosedEnergy { curves, goal };
    // Warm: the previous solution and the best component mean (a moved placement can move
    // the target in the clip's frame enough to change basins; both searches are short).
    let starts = match warm {
        Some(x) if x.len() == model.latent_dims() => {
            let mut starts = vec![x.to_vec()];
            starts.extend(best_starts(model, 0, 1, rng, |x| energy.evaluate(x, None)));
            starts
        }
        _ => best_starts(model, search.starts, search.optimized_starts, rng, |x| {
            energy.evaluate(x, None)
        }),
    };
    minimize_in_box(model, starts, search.max_iterations, |x, g| {
        energy.evaluate(x, g)
    })
}

/// The latent vector of the mixture's mean (the component means weighted).
pub(crate) fn mixture_mean(model: &MotionModel) -> Vec<f64> {
    let mut mean = vec![0.0; model.latent_dims()];
    for (w, mu) in model.gmm.weights.iter().zip(&model.gmm.means) {
        for (m, v) in mean.iter_mut().zip(mu) {
            *m += w * v;
        }
    }
    mean
}

/// The apex of a reach: the output frame of the model's mean clip at which `joint` is
/// farthest from where it starts, and that frame's canonical time.
pub(crate) fn apex(model: &MotionModel, joint: usize) -> (usize, f64) {
    let mean = mixture_mean(model);
    let clip = model.decode(&mean);
    let times = output_times(&model.warp(&mean));
    let d = model.reduction.feature_dims();
    let sk = &model.skeleton;
    let mut positions = vec![DVec3::ZERO; sk.num_joints()];
    let mut start = None;
    let mut best = (0, 0.0, f64::NEG_INFINITY);
    for (f, (row, tau)) in clip.features.chunks_exact(d).zip(&times).enumerate() {
        features::frame_positions(sk, row, &mut positions);
        let s = *start.get_or_insert(positions[joint]);
        let dist = positions[joint].distance(s);
        if dist > best.2 {
            best = (f, *tau, dist);
        }
    }
    (best.0, best.1)
}

/// The canonical time of output frame `frame` of the model's mean clip, or `None` past its end.
pub(crate) fn canonical_time_of_mean_frame(model: &MotionModel, frame: usize) -> Option<f64> {
    let times = output_times(&model.warp(&mixture_mean(model)));
    times.get(frame).copied()
}

/// The output frame of a decoded latent whose canonical time is nearest `tau`.
pub(crate) fn frame_nearest(model: &MotionModel, latent: &[f64], tau: f64) -> usize {
    let times = output_times(&model.warp(latent));
    times
        .iter()
        .enumerate()
        .min_by(|a, b| (a.1 - tau).abs().total_cmp(&(b.1 - tau).abs()))
        .map_or(0, |(f, _)| f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::database::{DatabaseConfig, build_database};
    use crate::stats::ModelParams;

    #[test]
    fn the_affine_curves_match_the_decoder_and_their_gradient_the_difference() {
        let dir = std::env::temp_dir().join(format!("ma-posed-{}", std::process::id()));
        let toml = crate::demo::write_demo_database(&dir).unwrap();
        let config = DatabaseConfig::from_path(&toml).unwrap();
        let db = build_database(&config, &crate::progress::NoProgress).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        let primitive = db
            .primitives
            .iter()
            .find(|p| p.name.starts_with("reach"))
            .expect("a demo reach");
        let params = ModelParams::new(crate::reduce::Method::Fpca, 4);
        let model =
            MotionModel::build(primitive, "demo", &params, &crate::progress::NoProgress).unwrap();
        let curves = AffineCurves::new(&model).unwrap();
        let p = model.spatial_dims();
        let x: Vec<f64> = model.training_latent[..model.latent_dims()].to_vec();
        let d = model.reduction.feature_dims();
        let coefficients = model.reduction.back_project(&x[..p]);
        let tau = 0.37 * (model.frames - 1) as f64;
        let expected = model.curves_at(&coefficients, &[tau]);
        let mut row = vec![0.0; d];
        curves.row_at(tau, &x[..p], &mut row);
        // The same row as `f0 + J s` (what a walk's steps use).
        let (f0, jac) = curves.affine_at(tau);
        for (f, v) in row.iter().enumerate() {
            let a = f0[f] + (0..p).map(|i| jac[f * p + i] * x[i]).sum::<f64>();
            assert!((a - v).abs() < 1e-9, "{a} vs {v}");
        }
        crate::stats::normalize_quaternions(&mut row);
        for (a, b) in row.iter().zip(&expected) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
        // The energy's gradient against central differences.
        let mut positions = vec![DVec3::ZERO; model.skeleton.num_joints()];
        features::frame_positions(&model.skeleton, &row, &mut positions);
        let goal = PosedGoal {
            first_pose: Some(positions.iter().map(|q| *q + DVec3::splat(3.0)).collect()),
            target: Some((
                positions.len() - 1,
                tau,
                positions[positions.len() - 1] + 5.0,
            )),
            inv_var_pose: 0.25,
            inv_var_target: 4.0,
        };
        let energy = PosedEnergy {
            curves: &curves,
            goal: &goal,
        };
        let mut g = vec![0.0; x.len()];
        energy.evaluate(&x, Some(&mut g));
        for i in 0..p {
            let h = 1e-5;
            let mut y = x.clone();
            y[i] += h;
            let plus = energy.evaluate(&y, None);
            y[i] -= 2.0 * h;
            let minus = energy.evaluate(&y, None);
            let numeric = (plus - minus) / (2.0 * h);
            assert!(
                (numeric - g[i]).abs() < 1e-4 * (1.0 + numeric.abs()),
                "{i}: {numeric} vs {}",
                g[i]
            );
        }
    }
}
