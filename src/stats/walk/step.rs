//! One step of a walk: its model with what the walk needs precomputed, the eq. 8 energy of a
//! step under its goal (root target, hips heading, continuity) with its analytic gradient,
//! and the bounded L-BFGS search.

use glam::DVec3;

use super::{FLOOR_MARGIN, WalkError, WalkParams, signed_angle};
use crate::motion::{FkScratch, frame_error};
use crate::motion::{
    Side, Skeleton, StepKind, canonical_forward, features, find_upper_leg, heading,
};
use crate::stats::StatsError;
use crate::stats::affine::{Affine, AffineCurves};
use crate::stats::model::MotionModel;
use crate::stats::synthesis::best_starts;
use crate::stats::temporal::output_times;

/// A step model with what the walk needs precomputed.
pub(super) struct StepModel<'a> {
    pub(super) model: &'a MotionModel,
    pub(super) stance: Option<Side>,
    pub(super) hips: [usize; 2],
    /// Raw (unnormalized) features at canonical frames 0 and T − 1: `f0 + J s`, J is D × p
    /// row-major by feature.
    pub(super) first: Affine,
    pub(super) last: Affine,
    /// Median ground displacement of a step (frame 0 to the frame after the last).
    pub(super) stride: f64,
    /// Mean signed angle from the step's travel direction to its hips' heading at the last
    /// frame.
    pub(super) end_heading_offset: f64,
    /// Mean signed angle from the canonical direction to the travel direction.
    pub(super) travel_angle: f64,
    /// The 1st percentile of the training clips' log-likelihoods.
    pub(super) unlikely_below: f64,
    /// A start (end) step's still stretch: raw features at its two ends, its first (last)
    /// [`REST_SECONDS`] on the mean clip's timing.
    pub(super) rest: Option<[Affine; 2]>,
}

/// How long a start step begins, and an end step ends, at rest (seconds; the "at rest" test's
/// 0.25 s with a margin).
const REST_SECONDS: f64 = 0.3;

impl<'a> StepModel<'a> {
    pub(super) fn new(model: &'a MotionModel) -> Result<StepModel<'a>, WalkError> {
        let sk = &model.skeleton;
        let hips = match (
            find_upper_leg(sk, Side::Left),
            find_upper_leg(sk, Side::Right),
        ) {
            (Some(l), Some(r)) => [l, r],
            _ => return Err(WalkError::NoHips(model.name.clone())),
        };
        let curves =
            AffineCurves::new(model).ok_or_else(|| WalkError::NotLinear(model.name.clone()))?;
        let (_, d) = curves.dims();
        let affine = |tau: f64| curves.affine_at(tau);
        let first = affine(0.0);
        let last_tau = (model.frames.max(1) - 1) as f64;
        let last = affine(last_tau);
        // Start and end steps: the canonical times of their still stretch on the mean clip.
        let kinds = model
            .steps
            .as_ref()
            .map(|s| s.kinds.clone())
            .unwrap_or_default();
        let mean_times = output_times(&model.warp(&vec![0.0; model.latent_dims()]));
        let rest_frames = (REST_SECONDS / model.frame_time.max(1e-9)).round() as usize;
        let rest = if kinds.contains(&StepKind::Cycle) || mean_times.len() <= rest_frames {
            None
        } else if kinds.contains(&StepKind::Start) {
            Some([first.clone(), affine(mean_times[rest_frames])])
        } else if kinds.contains(&StepKind::End) {
            let k = mean_times.len() - 1 - rest_frames;
            Some([affine(mean_times[k]), last.clone()])
        } else {
            None
        };
        let up = sk.up.vector();
        let forward = canonical_forward(sk.up);
        // Typical stride and headings from the training clips' decoded latents.
        let (mut strides, mut offsets, mut travels) = (Vec::new(), Vec::new(), Vec::new());
        let mut positions = vec![DVec3::ZERO; sk.num_joints()];
        for x in model.training_latent.chunks(model.latent_dims().max(1)) {
            let clip = model.decode(x);
            let n = clip.num_frames;
            if n < 2 {
                continue;
            }
            let row = |f: usize| &clip.features[f * d..(f + 1) * d];
            let root = |f: usize| DVec3::new(row(f)[0], row(f)[1], row(f)[2]);
            let next = root(n - 1) * 2.0 - root(n - 2);
            let travel = sk.up.on_ground(next - root(0));
            if travel.length() < 1e-9 {
                continue;
            }
            features::frame_positions(sk, row(n - 1), &mut positions);
            let hips_heading = heading(sk, &positions, features::quat(row(n - 1), 0));
            strides.push(travel.length());
            offsets.push(signed_angle(travel, hips_heading, up));
            travels.push(signed_angle(forward, travel, up));
        }
        if strides.is_empty() {
            return Err(
                StatsError::BadData(format!("{}: its steps do not travel", model.name)).into(),
            );
        }
        strides.sort_by(f64::total_cmp);
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let unlikely_below = model.log_likelihood_percentile(1);
        Ok(StepModel {
            model,
            stance: model.steps.as_ref().map(|s| s.stance),
            hips,
            first,
            last,
            stride: strides[strides.len() / 2],
            end_heading_offset: mean(&offsets),
            travel_angle: mean(&travels),
            unlikely_below,
            rest,
        })
    }
}

/// `f0 + J s` for a D × p row-major J.
fn affine_row(a: &Affine, s: &[f64], out: &mut [f64]) {
    let p = s.len();
    for (f, o) in out.iter_mut().enumerate() {
        *o = a.0[f]
            + a.1[f * p..(f + 1) * p]
                .iter()
                .zip(s)
                .map(|(j, v)| j * v)
                .sum::<f64>();
    }
}

/// `Jᵀ g` added into `out` (length p).
fn affine_pullback(a: &Affine, g: &[f64], out: &mut [f64]) {
    let p = out.len();
    for (f, gf) in g.iter().enumerate() {
        if *gf == 0.0 {
            continue;
        }
        for (o, j) in out.iter_mut().zip(&a.1[f * p..(f + 1) * p]) {
            *o += j * gf;
        }
    }
}

/// The constraints of one step, in its local (root-normalized) frame.
pub(super) struct StepGoal {
    /// Root ground position at the last frame.
    pub(super) target: DVec3,
    /// Wanted hips heading (unit, on the floor) at the last frame.
    pub(super) heading: DVec3,
    /// Joint positions wanted at the first frame (continuity), if any.
    pub(super) first_pose: Option<Vec<DVec3>>,
}

pub(super) struct StepEnergy<'a, 'b> {
    pub(super) step: &'b StepModel<'a>,
    pub(super) goal: &'b StepGoal,
    pub(super) inv_var_target: f64,
    pub(super) inv_var_heading: f64,
    pub(super) inv_var_pose: f64,
    /// Weight of a start (end) step's root staying still over its first (last) stretch.
    pub(super) inv_var_rest: f64,
    /// Weight of the likelihood floor: `½ w (floor − log p)²` below the step model's
    /// 1st-percentile log-likelihood plus [`FLOOR_MARGIN`], nothing above it.
    pub(super) inv_var_floor: f64,
}

impl StepEnergy<'_, '_> {
    /// Negative log posterior of eq. 8 and (when asked) its gradient.
    fn evaluate(&self, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        let model = self.step.model;
        let sk = &model.skeleton;
        let up = sk.up.vector();
        let nj = sk.num_joints();
        let p = model.spatial_dims();
        let d = model.reduction.feature_dims();
        let s = &x[..p];
        let mut g_x = vec![0.0; x.len()];
        let log_p = if grad.is_some() {
            let lp = model.gmm.log_density_gradient(x, &mut g_x);
            g_x.iter_mut().for_each(|v| *v = -*v);
            lp
        } else {
            model.log_likelihood(x)
        };
        let mut energy = -log_p;
        // The likelihood floor: a step stays as likely as 99 % of its training clips, so a
        // goal the data cannot meet is missed rather than met by a step off the data.
        let deficit = (self.step.unlikely_below + FLOOR_MARGIN - log_p).max(0.0);
        if deficit > 0.0 {
            energy += 0.5 * self.inv_var_floor * deficit * deficit;
            // d/dx of ½ w δ² is w δ (−∇log p), and g_x holds −∇log p.
            let scale = 1.0 + self.inv_var_floor * deficit;
            g_x.iter_mut().for_each(|v| *v *= scale);
        }
        let mut scratch = FkScratch::default();
        let mut positions = vec![DVec3::ZERO; nj];
        let mut g_pos = vec![DVec3::ZERO; nj];
        let mut row = vec![0.0; d];
        let mut g_row = vec![0.0; d];
        let want_grad = grad.is_some();
        // Last frame: root ground position and hips heading.
        affine_row(&self.step.last, s, &mut row);
        let root = DVec3::new(row[0], row[1], row[2]);
        let miss = sk.up.on_ground(root - self.goal.target);
        energy += 0.5 * self.inv_var_target * miss.length_squared();
        features::frame_positions(sk, &row, &mut positions);
        let [l, r] = self.step.hips;
        let forward = sk.up.on_ground((positions[l] - positions[r]).cross(up));
        let len = forward.length().max(1e-12);
        let cos = forward.dot(self.goal.heading) / len;
        energy += self.inv_var_heading * (1.0 - cos);
        if want_grad {
            g_row.iter_mut().for_each(|v| *v = 0.0);
            for k in 0..3 {
                g_row[k] += self.inv_var_target * miss[k];
            }
            // dE/dforward, then forward = flat(d × up), d = p_l − p_r.
            let g_f =
                -(self.goal.heading / len - forward * (cos / (len * len))) * self.inv_var_heading;
            let g_d = up.cross(sk.up.on_ground(g_f));
            g_pos.iter_mut().for_each(|v| *v = DVec3::ZERO);
            g_pos[l] = g_d;
            g_pos[r] = -g_d;
            pullback(sk, &row, &positions, &g_pos, &mut scratch, &mut g_row);
            affine_pullback(&self.step.last, &g_row, &mut g_x[..p]);
        }
        // First frame: continuity with the previous step.
        if let Some(pose) = &self.goal.first_pose {
            affine_row(&self.step.first, s, &mut row);
            features::frame_positions(sk, &row, &mut positions);
            for j in 0..nj {
                let e = positions[j] - pose[j];
                energy += 0.5 * self.inv_var_pose * e.length_squared();
                g_pos[j] = e * self.inv_var_pose;
            }
            if want_grad {
                g_row.iter_mut().for_each(|v| *v = 0.0);
                pullback(sk, &row, &positions, &g_pos, &mut scratch, &mut g_row);
                affine_pullback(&self.step.first, &g_row, &mut g_x[..p]);
            }
        }
        // Start and end steps: the root's ground position still over the rest stretch.
        if let Some([a, b]) = &self.step.rest {
            affine_row(a, s, &mut row);
            let from = DVec3::new(row[0], row[1], row[2]);
            affine_row(b, s, &mut row);
            let moved = sk.up.on_ground(DVec3::new(row[0], row[1], row[2]) - from);
            energy += 0.5 * self.inv_var_rest * moved.length_squared();
            if want_grad {
                g_row.iter_mut().for_each(|v| *v = 0.0);
                for k in 0..3 {
                    g_row[k] = self.inv_var_rest * moved[k];
                }
                affine_pullback(b, &g_row, &mut g_x[..p]);
                g_row[..3].iter_mut().for_each(|v| *v = -*v);
                affine_pullback(a, &g_row, &mut g_x[..p]);
            }
        }
        if let Some(g) = grad {
            g.copy_from_slice(&g_x);
        }
        energy
    }
}

/// Adds `(∂p/∂row)ᵀ g_pos` to `g_row` through the FK adjoint: with targets `p − g/2`,
/// `Σ |p − t|²` has gradient `Σ (∂p/∂row)ᵀ g` at `row`.
pub(crate) fn pullback(
    sk: &Skeleton,
    row: &[f64],
    positions: &[DVec3],
    g_pos: &[DVec3],
    scratch: &mut FkScratch,
    g_row: &mut [f64],
) {
    let targets: Vec<DVec3> = positions
        .iter()
        .zip(g_pos)
        .map(|(p, g)| *p - *g * 0.5)
        .collect();
    frame_error(sk, row, &targets, scratch, Some(g_row));
}

/// How many standard deviations of each latent coordinate a clip may go.
const LATENT_BOX: f64 = 5.0;

/// Best latent vector of one step under its goal (eq. 8 MAP), from the best starting points
/// (or from `warm` alone).
pub(super) fn solve_step(
    energy: &StepEnergy<'_, '_>,
    params: &WalkParams,
    warm: Option<&[f64]>,
    rng: &mut rand_xoshiro::Xoshiro256PlusPlus,
) -> Result<Vec<f64>, WalkError> {
    let model = energy.step.model;
    let dims = model.latent_dims();
    let starts = match warm {
        Some(x) if x.len() == dims => vec![x.to_vec()],
        _ => best_starts(model, params.starts, params.optimized_starts, rng, |x| {
            energy.evaluate(x, None)
        }),
    };
    Ok(minimize_in_box(
        model,
        starts,
        params.max_iterations,
        |x, g| energy.evaluate(x, g),
    )?)
}

/// The lowest point of `energy` (value, and gradient when asked) found by bounded L-BFGS from
/// each of `starts`. The search stays within ±[`LATENT_BOX`] standard deviations of the data: a
/// goal the data cannot meet is then missed (and reported) instead of leaving the motion space.
pub(crate) fn minimize_in_box(
    model: &MotionModel,
    starts: Vec<Vec<f64>>,
    max_iterations: usize,
    energy: impl Fn(&[f64], Option<&mut [f64]>) -> f64,
) -> Result<Vec<f64>, StatsError> {
    let dims = model.latent_dims();
    let std = model.latent_std();
    let lower: Vec<f64> = std.iter().map(|s| -LATENT_BOX * s).collect();
    let upper: Vec<f64> = std.iter().map(|s| LATENT_BOX * s).collect();
    let bounds = rcompat_lbfgsb::Bounds::new(lower.clone(), upper.clone())
        .map_err(|e| StatsError::Optimizer(format!("{e:?}")))?;
    let mut best: Option<(f64, Vec<f64>)> = None;
    for x0 in starts {
        let x0: Vec<f64> = x0
            .iter()
            .zip(lower.iter().zip(&upper))
            .map(|(v, (lo, hi))| v.clamp(*lo, *hi))
            .collect();
        // (point, energy, gradient) of the last evaluation: L-BFGS-B asks for the value and
        // then the gradient at the same point.
        type Evaluated = (Vec<f64>, f64, Vec<f64>);
        let cache: std::cell::RefCell<Option<Evaluated>> = Default::default();
        let eval = |x: &[f64]| -> (f64, Vec<f64>) {
            if let Some((cx, e, g)) = cache.borrow().as_ref()
                && cx == x
            {
                return (*e, g.clone());
            }
            let mut g = vec![0.0; x.len()];
            let e = energy(x, Some(&mut g));
            *cache.borrow_mut() = Some((x.to_vec(), e, g.clone()));
            (e, g)
        };
        let mut control = rcompat_lbfgsb::OptimControl::default_for_dimension(dims);
        control.maxit = max_iterations;
        control.factr = 1e5;
        control.pgtol = 0.0;
        let result = rcompat_lbfgsb::optim_lbfgsb_with_gradient(
            x0,
            bounds.clone(),
            |x| eval(x).0,
            |x| eval(x).1,
            control,
        )
        .map_err(|e| StatsError::Optimizer(format!("{e:?}")))?;
        if result.value.is_finite() && best.as_ref().is_none_or(|(b, _)| result.value < *b) {
            best = Some((result.value, result.par));
        }
    }
    best.map(|(_, x)| x)
        .ok_or_else(|| StatsError::Optimizer("no finite optimum".into()))
}
