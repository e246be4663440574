//! Walks along a ground path from chained stance-step primitives.
//!
//! **Placement.** A decoded step is root-normalized: it starts on the floor origin, its hips
//! facing the canonical direction. Steps are chained by composing placements: step k + 1 starts
//! where step k's root would be one frame after its last frame (linear extrapolation), turned
//! to the heading of its hips there ([`crate::motion::heading`], the rule normalization used).
//!
//! **Path following.** Each path segment is divided into a whole number of steps of about the
//! models' typical stride, so every waypoint is the root's ground position at the last frame of
//! some step. Each step's latent vector is the MAP of paper eq. 8 under three constraints:
//! its root's ground position at its last frame on the step's target, its hips' heading there
//! along the path (plus the heading offset the model's steps show at that phase), and — for
//! every step after the first — its first pose on the previous step's extrapolated pose
//! (continuity). The constraints are at canonical frames 0 and T − 1, where the decoded
//! features are affine in the spatial scores, so the gradient is analytic (FK adjoint).
//!
//! **Joins.** Neighbouring steps are joined by inertialization (Bollo 2016): the feature offset
//! and velocity offset between the previous step's extrapolated frame and the new step's first
//! frame decay to zero with a quintic over 0.25 s, so positions and velocities are continuous.
//!
//! **Foot lock** ([`crate::motion::lock_feet`]) then pins each stance foot.

use std::time::Instant;

use glam::{DQuat, DVec3};
use rand::SeedableRng as _;

use super::StatsError;
use super::model::{MotionModel, normalize_quaternions};
use crate::functional::BSplineBasis;
use crate::motion::{
    FootLockParams, Side, Skeleton, StepKind, Take, UpAxis, canonical_forward, features,
    find_upper_leg, heading, lock_feet,
};
use crate::progress::Progress;
use crate::reduce::{FkScratch, frame_error};

/// Walk-synthesis settings.
#[derive(Clone, Debug, PartialEq)]
pub struct WalkParams {
    pub seed: u64,
    /// Pin the stance feet afterwards.
    pub foot_lock: bool,
    /// Inertialization time of each join (seconds).
    pub blend_seconds: f64,
    /// Tolerance of the root's end position (cm, or 0.3 % of the height without units).
    pub sigma_target_cm: f64,
    /// Tolerance of the hips' heading, on `1 − cos θ`.
    pub sigma_heading: f64,
    /// Tolerance of the continuity of each joint with the previous step (cm).
    pub sigma_pose_cm: f64,
    /// Mixture samples scored as starting points (the component means always are).
    pub starts: usize,
    /// How many of the best starting points are optimized.
    pub optimized_starts: usize,
    pub max_iterations: usize,
}

impl Default for WalkParams {
    fn default() -> WalkParams {
        WalkParams {
            seed: 0,
            foot_lock: true,
            blend_seconds: 0.25,
            sigma_target_cm: 1.0,
            sigma_heading: 0.02,
            sigma_pose_cm: 2.0,
            starts: 16,
            optimized_starts: 2,
            max_iterations: 150,
        }
    }
}

/// Why a walk cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum WalkError {
    #[error("a path needs at least 2 waypoints, got {0}")]
    TooFewWaypoints(usize),
    #[error("waypoints {0} and {1} are the same point")]
    RepeatedWaypoint(usize, usize),
    #[error("no step models given")]
    NoModels,
    #[error("model `{0}` is not a primitive of stance steps (build it from a `steps` primitive)")]
    NotSteps(String),
    #[error("models `{0}` and `{1}` have different skeletons")]
    DifferentSkeletons(String, String),
    #[error("model `{0}`: walk synthesis needs a linear reduction")]
    NotLinear(String),
    #[error("model `{0}`: no left and right upper-leg joints to measure the heading")]
    NoHips(String),
    #[error("the synthesized walk has non-finite values (model `{0}`)")]
    NonFinite(String),
    #[error(transparent)]
    Stats(#[from] StatsError),
    #[error("cancelled")]
    Cancelled,
}

/// The step models of a walk: cycle steps alternated in order, and optional start / end steps
/// used for the first / last step when their stance side matches.
#[derive(Clone, Debug, Default)]
pub struct WalkModels<'a> {
    pub cycle: Vec<&'a MotionModel>,
    pub start: Vec<&'a MotionModel>,
    pub end: Vec<&'a MotionModel>,
}

impl<'a> WalkModels<'a> {
    /// Sorts models by their step kinds: `cycle` ones alternate left / right (left first),
    /// `start` / `end` ones are kept for the first and last step.
    pub fn from_models(models: &[&'a MotionModel]) -> WalkModels<'a> {
        let mut out = WalkModels::default();
        let has =
            |m: &MotionModel, k: StepKind| m.steps.as_ref().is_some_and(|s| s.kinds.contains(&k));
        for side in [Side::Left, Side::Right] {
            let of_side = |m: &&&MotionModel| m.steps.as_ref().is_some_and(|s| s.stance == side);
            if let Some(m) = models
                .iter()
                .filter(of_side)
                .find(|m| has(m, StepKind::Cycle))
            {
                out.cycle.push(m);
            }
            out.start.extend(
                models
                    .iter()
                    .filter(of_side)
                    .filter(|m| has(m, StepKind::Start) && !has(m, StepKind::Cycle)),
            );
            out.end.extend(
                models
                    .iter()
                    .filter(of_side)
                    .filter(|m| has(m, StepKind::End) && !has(m, StepKind::Cycle)),
            );
        }
        out
    }
}

/// One step of a walk.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct WalkStep {
    pub primitive: String,
    /// The stance foot (`left` / `right`).
    pub stance: Option<Side>,
    /// Output frames `start_frame..end_frame` (end exclusive).
    pub start_frame: usize,
    pub end_frame: usize,
    pub log_likelihood: f64,
    /// Ground distance from the root at the step's last frame to its target (file units).
    pub target_error: f64,
}

/// A synthesized walk.
#[derive(Clone, Debug)]
pub struct Walk {
    /// The walk (foot-locked when asked), at the models' frame rate, on their skeleton.
    pub take: Take,
    /// The same walk before foot locking.
    pub unlocked: Take,
    pub steps: Vec<WalkStep>,
    /// The stance foot of each output frame.
    pub stance: Vec<Option<Side>>,
    /// The step targets (root ground position at each step's last frame).
    pub targets: Vec<DVec3>,
    /// Per waypoint: the root's nearest ground approach (file units).
    pub waypoint_errors: Vec<f64>,
    /// What the user should know: missed waypoints, steps unlikely under their model.
    pub warnings: Vec<String>,
    pub seconds: f64,
}

/// The ground-plane axes of an up axis: X and Z for Y-up, X and Y for Z-up, Y and Z for X-up.
pub fn ground_axes(up: UpAxis) -> [usize; 2] {
    match up {
        UpAxis::Y => [0, 2],
        UpAxis::Z => [0, 1],
        UpAxis::X => [1, 2],
    }
}

/// A ground point from its two ground coordinates.
pub fn ground_point(up: UpAxis, a: f64, b: f64) -> DVec3 {
    let mut p = DVec3::ZERO;
    let [i, k] = ground_axes(up);
    p[i] = a;
    p[k] = b;
    p
}

fn flat(v: DVec3, up: DVec3) -> DVec3 {
    v - up * v.dot(up)
}

/// Signed angle about `up` from `a` to `b`.
fn signed_angle(a: DVec3, b: DVec3, up: DVec3) -> f64 {
    a.cross(b).dot(up).atan2(a.dot(b))
}

/// A step model with what the walk needs precomputed.
struct StepModel<'a> {
    model: &'a MotionModel,
    stance: Option<Side>,
    hips: [usize; 2],
    /// Raw (unnormalized) features at canonical frames 0 and T − 1: `f0 + J s`, J is D × p
    /// row-major by feature.
    first: (Vec<f64>, Vec<f64>),
    last: (Vec<f64>, Vec<f64>),
    /// Median ground displacement of a step (frame 0 to the frame after the last).
    stride: f64,
    /// Mean signed angle from the step's travel direction to its hips' heading at the last
    /// frame.
    end_heading_offset: f64,
    /// Mean signed angle from the canonical direction to the travel direction.
    travel_angle: f64,
    /// The 1st percentile of the training clips' log-likelihoods.
    unlikely_below: f64,
}

impl<'a> StepModel<'a> {
    fn new(model: &'a MotionModel) -> Result<StepModel<'a>, WalkError> {
        let linear = model
            .reduction
            .linear()
            .ok_or_else(|| WalkError::NotLinear(model.name.clone()))?;
        let sk = &model.skeleton;
        let hips = match (
            find_upper_leg(sk, Side::Left),
            find_upper_leg(sk, Side::Right),
        ) {
            (Some(l), Some(r)) => [l, r],
            _ => return Err(WalkError::NoHips(model.name.clone())),
        };
        let basis = BSplineBasis::new(model.basis_size)
            .ok_or_else(|| StatsError::BadData(format!("{}: basis size", model.name)))?;
        let p = linear.dims();
        let d = linear.feature_dims();
        let affine = |tau: f64| {
            let mut f0 = vec![0.0; d];
            model.raw_row_into(&basis, &linear.back_project(&vec![0.0; p]), tau, &mut f0);
            let mut jac = vec![0.0; d * p];
            let mut row = vec![0.0; d];
            for i in 0..p {
                let mut e = vec![0.0; p];
                e[i] = 1.0;
                model.raw_row_into(&basis, &linear.back_project(&e), tau, &mut row);
                for f in 0..d {
                    jac[f * p + i] = row[f] - f0[f];
                }
            }
            (f0, jac)
        };
        let first = affine(0.0);
        let last = affine((model.frames.max(1) - 1) as f64);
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
            let travel = flat(next - root(0), up);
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
        let mut ll = model.training_log_likelihoods();
        ll.sort_by(f64::total_cmp);
        let unlikely_below = ll.get(ll.len() / 100).copied().unwrap_or(f64::NEG_INFINITY);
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
        })
    }
}

/// `f0 + J s` for a D × p row-major J.
fn affine_row(a: &(Vec<f64>, Vec<f64>), s: &[f64], out: &mut [f64]) {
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
fn affine_pullback(a: &(Vec<f64>, Vec<f64>), g: &[f64], out: &mut [f64]) {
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
struct StepGoal {
    /// Root ground position at the last frame.
    target: DVec3,
    /// Wanted hips heading (unit, on the floor) at the last frame.
    heading: DVec3,
    /// Joint positions wanted at the first frame (continuity), if any.
    first_pose: Option<Vec<DVec3>>,
}

struct StepEnergy<'a, 'b> {
    step: &'b StepModel<'a>,
    goal: &'b StepGoal,
    inv_var_target: f64,
    inv_var_heading: f64,
    inv_var_pose: f64,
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
        let mut scratch = FkScratch::default();
        let mut positions = vec![DVec3::ZERO; nj];
        let mut g_pos = vec![DVec3::ZERO; nj];
        let mut row = vec![0.0; d];
        let mut g_row = vec![0.0; d];
        let want_grad = grad.is_some();
        // Last frame: root ground position and hips heading.
        affine_row(&self.step.last, s, &mut row);
        let root = DVec3::new(row[0], row[1], row[2]);
        let miss = flat(root - self.goal.target, up);
        energy += 0.5 * self.inv_var_target * miss.length_squared();
        features::frame_positions(sk, &row, &mut positions);
        let [l, r] = self.step.hips;
        let forward = flat((positions[l] - positions[r]).cross(up), up);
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
            let g_d = up.cross(flat(g_f, up));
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
        if let Some(g) = grad {
            g.copy_from_slice(&g_x);
        }
        energy
    }
}

/// Adds `(∂p/∂row)ᵀ g_pos` to `g_row` through the FK adjoint: with targets `p − g/2`,
/// `Σ |p − t|²` has gradient `Σ (∂p/∂row)ᵀ g` at `row`.
fn pullback(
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

/// How many standard deviations of each latent coordinate a step may go.
const LATENT_BOX: f64 = 5.0;

/// Best latent vector of one step under its goal (eq. 8 MAP), from the best starting points.
fn solve_step(
    energy: &StepEnergy<'_, '_>,
    params: &WalkParams,
    rng: &mut rand_xoshiro::Xoshiro256PlusPlus,
) -> Result<Vec<f64>, WalkError> {
    let model = energy.step.model;
    let dims = model.latent_dims();
    let mut starts: Vec<Vec<f64>> = model.gmm.means.clone();
    for _ in 0..params.starts {
        let mut x = vec![0.0; dims];
        model.gmm.sample(rng, &mut x);
        starts.push(x);
    }
    let mut scored: Vec<(f64, Vec<f64>)> = starts
        .into_iter()
        .map(|x| (energy.evaluate(&x, None), x))
        .filter(|(e, _)| e.is_finite())
        .collect();
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    // The search stays within ±LATENT_BOX standard deviations of the data: a path the data
    // cannot follow then misses its targets (and says so) instead of leaving the motion space.
    let std = model.latent_std();
    let lower: Vec<f64> = std.iter().map(|s| -LATENT_BOX * s).collect();
    let upper: Vec<f64> = std.iter().map(|s| LATENT_BOX * s).collect();
    let bounds = rcompat_lbfgsb::Bounds::new(lower.clone(), upper.clone())
        .map_err(|e| StatsError::Optimizer(format!("{e:?}")))?;
    let mut best: Option<(f64, Vec<f64>)> = None;
    for (_, x0) in scored.into_iter().take(params.optimized_starts.max(1)) {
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
            let e = energy.evaluate(x, Some(&mut g));
            *cache.borrow_mut() = Some((x.to_vec(), e, g.clone()));
            (e, g)
        };
        let mut control = rcompat_lbfgsb::OptimControl::default_for_dimension(dims);
        control.maxit = params.max_iterations;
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
        .ok_or_else(|| StatsError::Optimizer("no finite optimum".into()).into())
}

/// Quintic inertialization offset at time `t` (Bollo 2016): starts at `x0` with velocity
/// `v0` and reaches 0 with zero velocity and acceleration at `t1`.
fn inertialize(x0: f64, v0: f64, t1: f64, t: f64) -> f64 {
    let mut t1 = t1;
    if x0 * v0 < 0.0 {
        t1 = t1.min(-5.0 * x0 / v0);
    }
    if t >= t1 || t1 <= 0.0 {
        return 0.0;
    }
    let a0 = (-8.0 * v0 * t1 - 20.0 * x0) / (t1 * t1);
    let a = -(a0 * t1 * t1 + 6.0 * v0 * t1 + 12.0 * x0) / (2.0 * t1.powi(5));
    let b = (3.0 * a0 * t1 * t1 + 16.0 * v0 * t1 + 30.0 * x0) / (2.0 * t1.powi(4));
    let c = -(3.0 * a0 * t1 * t1 + 12.0 * v0 * t1 + 20.0 * x0) / (2.0 * t1.powi(3));
    ((((a * t + b) * t + c) * t + 0.5 * a0) * t + v0) * t + x0
}

/// One planned step: its target (the root's ground position at its last frame), the path
/// direction there, and whether the target is a waypoint.
struct Planned {
    target: DVec3,
    direction: DVec3,
    waypoint: bool,
}

/// The planned steps: every segment divided into whole steps of about `stride`.
fn plan(waypoints: &[DVec3], stride: f64) -> Vec<Planned> {
    let mut targets = Vec::new();
    for w in waypoints.windows(2) {
        let n = ((w[1] - w[0]).length() / stride).round().max(1.0) as usize;
        for j in 1..=n {
            targets.push(w[0] + (w[1] - w[0]) * (j as f64 / n as f64));
        }
    }
    let last_dir = (waypoints[waypoints.len() - 1] - waypoints[waypoints.len() - 2]).normalize();
    let first_dir = (waypoints[1] - waypoints[0]).normalize();
    // The heading of step m: the direction from 2 targets before to 2 after, so a corner's
    // turn is spread over about four steps.
    let at = |i: isize| -> DVec3 {
        if i < 0 {
            waypoints[0] + first_dir * (stride * i as f64)
        } else if (i as usize) < targets.len() {
            targets[i as usize]
        } else {
            targets[targets.len() - 1]
                + last_dir * (stride * (i as usize + 1 - targets.len()) as f64)
        }
    };
    (0..targets.len())
        .map(|m| {
            let m = m as isize;
            let dir = (at(m + HEADING_REACH) - at(m - HEADING_REACH)).normalize_or_zero();
            let dir = if dir == DVec3::ZERO { last_dir } else { dir };
            let target = targets[m as usize];
            Planned {
                target,
                direction: dir,
                waypoint: waypoints.iter().any(|w| w.distance(target) < 1e-9),
            }
        })
        .collect()
}

/// How many steps ahead and behind the heading of a step looks along the path.
const HEADING_REACH: isize = 2;

/// Synthesizes a walk along `waypoints` (ground points in file units, see [`ground_point`]).
pub fn synthesize_walk(
    models: &WalkModels<'_>,
    waypoints: &[DVec3],
    params: &WalkParams,
    progress: &dyn Progress,
) -> Result<Walk, WalkError> {
    let started = Instant::now();
    if waypoints.len() < 2 {
        return Err(WalkError::TooFewWaypoints(waypoints.len()));
    }
    for (i, w) in waypoints.windows(2).enumerate() {
        if w[0].distance(w[1]) < 1e-9 {
            return Err(WalkError::RepeatedWaypoint(i, i + 1));
        }
    }
    let all: Vec<&MotionModel> = models
        .cycle
        .iter()
        .chain(&models.start)
        .chain(&models.end)
        .copied()
        .collect();
    let first = *all.first().ok_or(WalkError::NoModels)?;
    if models.cycle.is_empty() {
        return Err(WalkError::NoModels);
    }
    for m in &all {
        if m.steps.is_none() {
            return Err(WalkError::NotSteps(m.name.clone()));
        }
        if !m
            .skeleton
            .same_structure(&first.skeleton, 1e-6 * first.skeleton.height.max(1.0))
        {
            return Err(WalkError::DifferentSkeletons(
                first.name.clone(),
                m.name.clone(),
            ));
        }
    }
    fn prepare<'a>(list: &[&'a MotionModel]) -> Result<Vec<StepModel<'a>>, WalkError> {
        list.iter().map(|m| StepModel::new(m)).collect()
    }
    let cycle = prepare(&models.cycle)?;
    let starts = prepare(&models.start)?;
    let ends = prepare(&models.end)?;
    let sk = first.skeleton.clone();
    let up = sk.up.vector();
    let nj = sk.num_joints();
    let d = features::dims(&sk);
    let cm = sk.units.cm_per_unit();
    let to_units =
        |cm_value: f64| cm.map_or(0.003 * sk.height.max(1e-9) * cm_value, |c| cm_value / c);
    let stride = cycle.iter().map(|s| s.stride).sum::<f64>() / cycle.len() as f64;
    let waypoints: Vec<DVec3> = waypoints.iter().map(|w| flat(*w, up)).collect();
    let planned = plan(&waypoints, stride);
    let total = planned.len();
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(params.seed);
    let frame_time = first.frame_time;
    let blend = params.blend_seconds;
    // Placement of the current step: world = rotation · local + offset.
    let forward = canonical_forward(sk.up);
    let start_dir = (waypoints[1] - waypoints[0]).normalize();
    let first_travel = cycle[0].travel_angle;
    let mut rotation =
        DQuat::from_axis_angle(up, signed_angle(forward, start_dir, up) - first_travel);
    let mut offset = waypoints[0];
    // Previous step's extrapolated frame (world features), its velocity, and its world pose.
    let mut previous: Option<(Vec<f64>, Vec<f64>, Vec<DVec3>)> = None;
    let mut rows: Vec<f64> = Vec::new();
    let mut stance = Vec::new();
    let mut steps = Vec::new();
    let mut warnings = Vec::new();
    let mut positions = vec![DVec3::ZERO; nj];
    for (m, planned_step) in planned.iter().enumerate() {
        let (target, path_dir) = (&planned_step.target, &planned_step.direction);
        if progress.is_cancelled() {
            return Err(WalkError::Cancelled);
        }
        progress.report("walk", m, total);
        let cyc = &cycle[m % cycle.len()];
        let pick = |list: &'_ [StepModel<'_>]| list.iter().position(|s| s.stance == cyc.stance);
        let step = match (m, m + 1 == total) {
            (0, _) if pick(&starts).is_some() => &starts[pick(&starts).expect("found")],
            (_, true) if m > 0 && pick(&ends).is_some() => &ends[pick(&ends).expect("found")],
            _ => cyc,
        };
        let model = step.model;
        let inv = rotation.inverse();
        let wanted = DQuat::from_axis_angle(up, step.end_heading_offset) * *path_dir;
        let goal = StepGoal {
            target: inv * (*target - offset),
            heading: flat(inv * wanted, up).normalize(),
            first_pose: previous
                .as_ref()
                .map(|(_, _, pose)| pose.iter().map(|p| inv * (*p - offset)).collect()),
        };
        let sigma = |cm_value: f64| {
            let s = to_units(cm_value);
            1.0 / (s * s)
        };
        let energy = StepEnergy {
            step,
            goal: &goal,
            // Waypoints are where the path is checked: 4× the weight there.
            inv_var_target: sigma(params.sigma_target_cm)
                * if planned_step.waypoint { 4.0 } else { 1.0 },
            inv_var_heading: 1.0 / (params.sigma_heading * params.sigma_heading),
            inv_var_pose: sigma(params.sigma_pose_cm),
        };
        let x = solve_step(&energy, params, &mut rng)?;
        let clip = model.decode(&x);
        let n = clip.num_frames;
        // To world coordinates.
        let mut world: Vec<f64> = clip.features.clone();
        for row in world.chunks_exact_mut(d) {
            let root = rotation * DVec3::new(row[0], row[1], row[2]) + offset;
            row[..3].copy_from_slice(&root.to_array());
            let q = rotation * features::quat(row, 0);
            row[3..7].copy_from_slice(&[q.w, q.x, q.y, q.z]);
        }
        if let Some((prev_row, prev_vel, _)) = &previous {
            // Same hemisphere as the previous frame, then inertialize the join.
            for j in 0..nj {
                let k = 3 + 4 * j;
                let dot: f64 = (0..4).map(|c| prev_row[k + c] * world[k + c]).sum();
                if dot < 0.0 {
                    for f in 0..n {
                        for c in 0..4 {
                            world[f * d + k + c] = -world[f * d + k + c];
                        }
                    }
                }
            }
            let t1 = blend.min((n.saturating_sub(2)) as f64 * frame_time);
            let x0: Vec<f64> = (0..d).map(|i| prev_row[i] - world[i]).collect();
            let v0: Vec<f64> = (0..d)
                .map(|i| {
                    let own = if n > 1 { world[d + i] - world[i] } else { 0.0 };
                    (prev_vel[i] - own) / frame_time
                })
                .collect();
            for f in 0..n {
                let t = f as f64 * frame_time;
                for i in 0..d {
                    world[f * d + i] += inertialize(x0[i], v0[i], t1, t);
                }
                normalize_quaternions(&mut world[f * d..(f + 1) * d]);
            }
        }
        // The last frame's root against its target.
        let last = &world[(n - 1) * d..n * d];
        let target_error = flat(DVec3::new(last[0], last[1], last[2]) - *target, up).length();
        // The extrapolated frame after the last: the next step's start.
        let prev_row = if n > 1 {
            &world[(n - 2) * d..(n - 1) * d]
        } else {
            last
        };
        let velocity: Vec<f64> = last.iter().zip(prev_row).map(|(a, b)| a - b).collect();
        let mut next: Vec<f64> = last.iter().zip(&velocity).map(|(a, v)| a + v).collect();
        normalize_quaternions(&mut next);
        features::frame_positions(&sk, &next, &mut positions);
        let hips = heading(&sk, &positions, features::quat(&next, 0));
        rotation = DQuat::from_axis_angle(up, signed_angle(forward, hips, up));
        offset = flat(DVec3::new(next[0], next[1], next[2]), up);
        let start_frame = rows.len() / d;
        let log_likelihood = model.log_likelihood(&x);
        if log_likelihood < step.unlikely_below {
            warnings.push(format!(
                "step {} ({}) is unlikely under its model: log-likelihood {log_likelihood:.1}, below \
                 {:.1} (1 % of its training clips); the path asks for a step the data hardly contain",
                m + 1,
                model.name,
                step.unlikely_below
            ));
        }
        steps.push(WalkStep {
            primitive: model.name.clone(),
            stance: step.stance,
            start_frame,
            end_frame: start_frame + n,
            log_likelihood,
            target_error,
        });
        stance.extend(std::iter::repeat_n(step.stance, n));
        rows.extend_from_slice(&world);
        previous = Some((next, velocity, positions.clone()));
    }
    progress.report("walk", total, total);
    if let Some(bad) = rows.iter().position(|v| !v.is_finite()) {
        let frame = bad / d;
        let name = steps
            .iter()
            .find(|s| frame < s.end_frame)
            .map_or_else(|| first.name.clone(), |s| s.primitive.clone());
        return Err(WalkError::NonFinite(name));
    }
    let frames = rows.len() / d;
    let mut root = Vec::with_capacity(frames);
    let mut rotations = Vec::with_capacity(frames * nj);
    for row in rows.chunks_exact(d) {
        root.push(DVec3::new(row[0], row[1], row[2]));
        rotations.extend((0..nj).map(|j| features::quat(row, j).normalize()));
    }
    let unlocked = Take {
        skeleton: sk.clone(),
        frame_time,
        root_translation: root,
        rotations,
        varying: Vec::new(),
    };
    let mut take = unlocked.clone();
    if params.foot_lock {
        lock_feet(&mut take, &stance, &FootLockParams::default());
    }
    let waypoint_errors: Vec<f64> = waypoints
        .iter()
        .map(|w| {
            take.root_translation
                .iter()
                .map(|r| flat(*r - *w, up).length())
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let tolerance = to_units(10.0);
    for (i, e) in waypoint_errors.iter().enumerate() {
        if *e > tolerance {
            warnings.push(format!(
                "the walk passes waypoint {} at {e:.2} file units (more than {tolerance:.2}); \
                 segments much shorter than a step ({stride:.1} file units) cannot be walked exactly",
                i + 1
            ));
        }
    }
    Ok(Walk {
        take,
        unlocked,
        steps,
        stance,
        targets: planned.iter().map(|p| p.target).collect(),
        waypoint_errors,
        warnings,
        seconds: started.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inertialization_starts_at_the_offset_and_ends_at_rest() {
        for (x0, v0) in [(1.0, 0.0), (1.0, 3.0), (-2.0, 1.0), (0.5, -10.0)] {
            let t1 = 0.25;
            assert!((inertialize(x0, v0, t1, 0.0) - x0).abs() < 1e-12);
            let h = 1e-6;
            let slope = (inertialize(x0, v0, t1, h) - inertialize(x0, v0, t1, 0.0)) / h;
            assert!(
                (slope - v0).abs() < 1e-3 * (1.0 + v0.abs()),
                "{slope} vs {v0}"
            );
            assert_eq!(inertialize(x0, v0, t1, t1), 0.0);
            assert!(inertialize(x0, v0, t1, t1 - 1e-4).abs() < 1e-6);
        }
    }

    #[test]
    fn the_plan_hits_every_waypoint_with_whole_steps() {
        let w = [
            DVec3::ZERO,
            DVec3::new(0.0, 0.0, 300.0),
            DVec3::new(300.0, 0.0, 300.0),
        ];
        let p = plan(&w, 70.0);
        assert_eq!(p.len(), 4 + 4);
        assert!(p[3].target.distance(w[1]) < 1e-9 && p[7].target.distance(w[2]) < 1e-9);
        assert!(p[3].waypoint && p[7].waypoint && !p[2].waypoint);
        // At the corner the heading is half way round; the turn is spread over its neighbours.
        let corner = p[3].direction;
        assert!(p[4].direction.x > corner.x && p[4].direction.x < 1.0);
        assert!((corner.x - corner.z).abs() < 1e-9 && corner.x > 0.0);
        assert_eq!(ground_point(UpAxis::Y, 1.0, 2.0), DVec3::new(1.0, 0.0, 2.0));
        assert_eq!(ground_point(UpAxis::Z, 1.0, 2.0), DVec3::new(1.0, 2.0, 0.0));
    }
}
