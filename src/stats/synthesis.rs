//! Constrained synthesis (paper eq. 8): the latent vector maximizing
//! `log P(c | x) + log P(x)`, where `P(x)` is the mixture and `P(c | x)` a Gaussian on each
//! constraint's error (position: `σ_p`, orientation: `σ_r` on `1 − ⟨q, q*⟩²`).
//!
//! The search starts from the best of several mixture samples and component means and runs
//! L-BFGS on the negative log posterior: the prior's gradient is analytic, the constraints'
//! gradient is a central difference in latent space (each costs one decoded frame per constraint).

use std::time::Instant;

use glam::{DQuat, DVec3};
use rand::SeedableRng as _;

use super::StatsError;
use super::model::{MotionModel, SampledClip};
use super::temporal::output_times;
use crate::motion::features;

/// Which output frame a constraint applies to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FrameRef {
    Index(usize),
    Last,
}

/// "Joint J at frame F at position (x, y, z)", optionally with a world orientation.
#[derive(Clone, Debug, PartialEq)]
pub struct Constraint {
    pub joint: usize,
    pub frame: FrameRef,
    pub position: DVec3,
    pub orientation: Option<DQuat>,
}

/// Why a constraint's text cannot be read ([`Constraint::parse`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ConstraintError {
    #[error("`{0}`: expected JOINT@FRAME=X,Y,Z[,QW,QX,QY,QZ], e.g. RightHand@last=10,140,30")]
    Syntax(String),
    #[error("`{text}`: no joint `{joint}` in the skeleton (joints: {joints})")]
    UnknownJoint {
        text: String,
        joint: String,
        joints: String,
    },
    #[error("`{text}`: frame `{frame}` is not a number or `last`")]
    Frame { text: String, frame: String },
    #[error(
        "`{text}`: frame {frame} is past the longest clip the model makes ({longest} frames, 0..{last}); use `last` for the last frame",
        last = .longest - 1
    )]
    PastTheEnd {
        text: String,
        frame: usize,
        longest: usize,
    },
}

impl Constraint {
    /// Parses `JOINT@FRAME=X,Y,Z` or `JOINT@FRAME=X,Y,Z,QW,QX,QY,QZ`; `FRAME` is a number
    /// (output frame, from 0) or `last`; positions are in file units, root-normalized space.
    pub fn parse(text: &str, model: &MotionModel) -> Result<Constraint, ConstraintError> {
        let syntax = || ConstraintError::Syntax(text.to_string());
        let (joint_frame, values) = text.split_once('=').ok_or_else(syntax)?;
        let (joint, frame) = joint_frame.split_once('@').ok_or_else(syntax)?;
        let joint = model.skeleton.joint_index(joint.trim()).ok_or_else(|| {
            ConstraintError::UnknownJoint {
                text: text.to_string(),
                joint: joint.trim().to_string(),
                joints: model
                    .skeleton
                    .joints
                    .iter()
                    .map(|j| j.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            }
        })?;
        let frame = match frame.trim() {
            "last" => FrameRef::Last,
            f => {
                let i: usize = f.parse().map_err(|_| ConstraintError::Frame {
                    text: text.to_string(),
                    frame: f.to_string(),
                })?;
                let longest = model.longest_clip_frames();
                if i >= longest {
                    return Err(ConstraintError::PastTheEnd {
                        text: text.to_string(),
                        frame: i,
                        longest,
                    });
                }
                FrameRef::Index(i)
            }
        };
        let v: Vec<f64> = values
            .split(',')
            .map(|s| s.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| syntax())?;
        if v.iter().any(|x| !x.is_finite()) || !(v.len() == 3 || v.len() == 7) {
            return Err(syntax());
        }
        let orientation =
            (v.len() == 7).then(|| DQuat::from_xyzw(v[4], v[5], v[6], v[3]).normalize());
        Ok(Constraint {
            joint,
            frame,
            position: DVec3::new(v[0], v[1], v[2]),
            orientation,
        })
    }
}

/// Synthesis settings.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthesisParams {
    /// Position tolerance σ_p in file units; `None`: 0.5 cm (or 0.3 % of the height).
    pub sigma_position: Option<f64>,
    /// Orientation tolerance σ_r on `1 − ⟨q, q*⟩²`.
    pub sigma_orientation: f64,
    /// Mixture samples tried as starting points (component means are always tried).
    pub starts: usize,
    /// How many of the best starting points are optimized.
    pub optimized_starts: usize,
    pub max_iterations: usize,
    pub seed: u64,
}

impl Default for SynthesisParams {
    fn default() -> SynthesisParams {
        SynthesisParams {
            sigma_position: None,
            sigma_orientation: 0.01,
            starts: 32,
            optimized_starts: 3,
            max_iterations: 200,
            seed: 0,
        }
    }
}

/// A synthesized clip and how well it meets the constraints.
#[derive(Clone, Debug)]
pub struct Synthesis {
    pub clip: SampledClip,
    pub log_likelihood: f64,
    /// Per constraint: position error in file units.
    pub position_errors: Vec<f64>,
    pub iterations: usize,
    pub seconds: f64,
}

struct Posterior<'a> {
    model: &'a MotionModel,
    constraints: &'a [Constraint],
    inv_var_p: f64,
    inv_var_r: f64,
}

impl Posterior<'_> {
    /// World position and orientation of each constraint's joint at its frame.
    fn constraint_poses(&self, x: &[f64]) -> Vec<(DVec3, DQuat)> {
        let m = self.model;
        let p = m.spatial_dims();
        let coefficients = m.reduction.back_project(&x[..p]);
        let times = output_times(&m.warp(x));
        let nj = m.skeleton.num_joints();
        let mut positions = vec![DVec3::ZERO; nj];
        self.constraints
            .iter()
            .map(|c| {
                let f = match c.frame {
                    FrameRef::Last => times.len() - 1,
                    FrameRef::Index(i) => i.min(times.len() - 1),
                };
                let row = m.curves_at(&coefficients, &times[f..=f]);
                features::frame_positions(&m.skeleton, &row, &mut positions);
                let mut q = DQuat::IDENTITY;
                let mut j = Some(c.joint);
                let mut chain = Vec::new();
                while let Some(i) = j {
                    chain.push(i);
                    j = m.skeleton.joints[i].parent;
                }
                for &i in chain.iter().rev() {
                    q *= features::quat(&row, i);
                }
                (positions[c.joint], q)
            })
            .collect()
    }

    /// `−log P(c | x)` (up to a constant).
    fn constraint_energy(&self, x: &[f64]) -> f64 {
        self.constraint_poses(x)
            .iter()
            .zip(self.constraints)
            .map(|((p, q), c)| {
                let mut e = 0.5 * self.inv_var_p * p.distance_squared(c.position);
                if let Some(target) = c.orientation {
                    let dot = q.dot(target);
                    e += 0.5 * self.inv_var_r * (1.0 - dot * dot).powi(2);
                }
                e
            })
            .sum()
    }

    fn energy(&self, x: &[f64]) -> f64 {
        self.constraint_energy(x) - self.model.log_likelihood(x)
    }

    fn gradient(&self, x: &[f64], std: &[f64]) -> Vec<f64> {
        let mut g = vec![0.0; x.len()];
        self.model.gmm.log_density_gradient(x, &mut g);
        g.iter_mut().for_each(|v| *v = -*v);
        let mut y = x.to_vec();
        for i in 0..x.len() {
            let h = 1e-5 * std[i].max(1e-9);
            y[i] = x[i] + h;
            let plus = self.constraint_energy(&y);
            y[i] = x[i] - h;
            let minus = self.constraint_energy(&y);
            y[i] = x[i];
            g[i] += (plus - minus) / (2.0 * h);
        }
        g
    }
}

/// The starting points of an eq. 8 search: the mixture's component means and `samples`
/// draws from it, the `keep` (at least 1) of lowest finite `energy`, best first.
pub(crate) fn best_starts(
    model: &MotionModel,
    samples: usize,
    keep: usize,
    rng: &mut rand_xoshiro::Xoshiro256PlusPlus,
    energy: impl Fn(&[f64]) -> f64,
) -> Vec<Vec<f64>> {
    let mut starts: Vec<Vec<f64>> = model.gmm.means.clone();
    for _ in 0..samples {
        let mut x = vec![0.0; model.latent_dims()];
        model.gmm.sample(rng, &mut x);
        starts.push(x);
    }
    let mut scored: Vec<(f64, Vec<f64>)> = starts
        .into_iter()
        .map(|x| (energy(&x), x))
        .filter(|(e, _)| e.is_finite())
        .collect();
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    scored
        .into_iter()
        .take(keep.max(1))
        .map(|(_, x)| x)
        .collect()
}

/// Finds the most probable clip meeting the constraints (eq. 8).
pub fn synthesize(
    model: &MotionModel,
    constraints: &[Constraint],
    params: &SynthesisParams,
) -> Result<Synthesis, StatsError> {
    let started = Instant::now();
    let sigma_p = params.sigma_position.unwrap_or_else(|| {
        model
            .skeleton
            .units
            .cm_per_unit()
            .map_or(0.003 * model.skeleton.height.max(1e-9), |c| 0.5 / c)
    });
    let posterior = Posterior {
        model,
        constraints,
        inv_var_p: 1.0 / (sigma_p * sigma_p),
        inv_var_r: 1.0 / (params.sigma_orientation * params.sigma_orientation),
    };
    let dims = model.latent_dims();
    let std = model.latent_std();
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(params.seed);
    let starts = best_starts(
        model,
        params.starts,
        params.optimized_starts,
        &mut rng,
        |x| posterior.energy(x),
    );
    let mut best: Option<(f64, Vec<f64>)> = None;
    let mut iterations = 0;
    for x0 in starts {
        let bounds = rcompat_lbfgsb::Bounds::unbounded(dims);
        let mut control = rcompat_lbfgsb::OptimControl::default_for_dimension(dims);
        control.maxit = params.max_iterations;
        control.factr = 1e5;
        control.pgtol = 0.0;
        let result = rcompat_lbfgsb::optim_lbfgsb_with_gradient(
            x0,
            bounds,
            |x| posterior.energy(x),
            |x| posterior.gradient(x, &std),
            control,
        )
        .map_err(|e| StatsError::Optimizer(format!("{e:?}")))?;
        iterations += result.counts.gradient;
        if result.value.is_finite() && best.as_ref().is_none_or(|(b, _)| result.value < *b) {
            best = Some((result.value, result.par));
        }
    }
    let (_, x) = best.ok_or_else(|| StatsError::Optimizer("no finite optimum".into()))?;
    let position_errors = posterior
        .constraint_poses(&x)
        .iter()
        .zip(constraints)
        .map(|((p, _), c)| p.distance(c.position))
        .collect();
    let clip = model.decode(&x);
    Ok(Synthesis {
        log_likelihood: model.log_likelihood(&x),
        clip,
        position_errors,
        iterations,
        seconds: started.elapsed().as_secs_f64(),
    })
}
