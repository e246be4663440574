//! One L-BFGS-B run of eq. 7 ([`optimize_weights`]) and what it found ([`WeightRun`]).

use super::objective::SfpcaObjective;
use super::params::SfpcaParams;
use super::steps::StepVariables;
use super::study::WeightSteps;
use crate::progress::Progress;
use crate::reduce::error::ReduceError;

/// Objective and gradient evaluations of an L-BFGS-B run.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct RunCounts {
    pub evaluations: usize,
    pub gradients: usize,
}

impl RunCounts {
    /// Adds another run's counts.
    pub fn add(&mut self, other: RunCounts) {
        self.evaluations += other.evaluations;
        self.gradients += other.gradients;
    }
}

/// One L-BFGS-B run of eq. 7 and the best weights it evaluated.
pub(super) struct WeightRun {
    pub f_best: f64,
    pub w_best: Vec<f64>,
    pub counts: RunCounts,
    /// The optimizer's stopping message.
    pub message: String,
}

/// Minimizes `objective` by L-BFGS-B from `w0` (objective `f0`) in the variables of `steps`,
/// each weight at least `params.lower_bound`. `progress` gets the objective after every gradient evaluation,
/// numbered on from `earlier` iterations of the fit, and is polled for cancellation.
pub(super) fn optimize_weights(
    objective: &SfpcaObjective,
    (w0, f0): (&[f64], f64),
    params: &SfpcaParams,
    steps: WeightSteps,
    progress: &dyn Progress,
    earlier: usize,
) -> Result<WeightRun, ReduceError> {
    let d = w0.len();
    let steps = StepVariables {
        steps,
        sharing: params.sharing,
        d,
    };
    let (theta0, lower, upper) = steps.start(w0, params.lower_bound);
    let np = theta0.len();
    let bounds = rcompat_lbfgsb::Bounds::new(lower, upper)
        .map_err(|e| ReduceError::Optimizer(format!("{e:?}")))?;
    let mut control = rcompat_lbfgsb::OptimControl::default_for_dimension(np);
    control.maxit = params.max_iterations;
    control.factr = params.factr;
    control.pgtol = params.pgtol;
    // L-BFGS-B stops when an iteration lowers f by less than factr·ε·max(|f|, 1): relative
    // above 1, absolute below. Eq. 7's objective is in file units², so a primitive that
    // barely moves (a stand: f ≈ 1e-4 cm²) would stop after a step or two. Where f0 < 1 the
    // optimizer sees f / f0, which starts at 1: the test is then as strict, relative to the
    // start, as it is for a fit whose objective is above 1 (those are left as they are). The
    // quasi-Newton steps do not depend on the scale.
    let scale = if f0.is_finite() && f0 > 0.0 && f0 < 1.0 {
        1.0 / f0
    } else {
        1.0
    };
    let cancelled = std::cell::Cell::new(false);
    let failure = std::cell::RefCell::new(None);
    let evaluations = std::cell::Cell::new(0usize);
    let gradients = std::cell::Cell::new(0usize);
    let best = std::cell::RefCell::new((f0, w0.to_vec()));
    // (parameters, objective, gradient) of the last value evaluation.
    type Evaluated = (Vec<f64>, f64, Vec<f64>);
    let cached: std::cell::RefCell<Option<Evaluated>> = std::cell::RefCell::new(None);
    // Reports an iteration; `false` when the caller asked to stop.
    let on_iter = |iteration: usize, f: f64| {
        progress.objective(earlier + iteration, f);
        !progress.is_cancelled()
    };
    let value = |theta: &[f64]| -> f64 {
        if cancelled.get() {
            return f64::NAN;
        }
        evaluations.set(evaluations.get() + 1);
        let w = steps.weights(theta);
        // The optimizer asks for the gradient at the same point right after the value: compute
        // both at once (the gradient costs less than a second evaluation).
        match objective.evaluate(&w, true) {
            Ok((f, g)) => {
                *cached.borrow_mut() = g.map(|g| (theta.to_vec(), f, g));
                let mut b = best.borrow_mut();
                if f < b.0 {
                    *b = (f, w);
                }
                f * scale
            }
            Err(e) => {
                *failure.borrow_mut() = Some(e);
                f64::NAN
            }
        }
    };
    let scaled = |mut g: Vec<f64>| {
        g.iter_mut().for_each(|v| *v *= scale);
        g
    };
    let grad = |theta: &[f64]| -> Vec<f64> {
        if cancelled.get() {
            return vec![f64::NAN; theta.len()];
        }
        gradients.set(gradients.get() + 1);
        let hit = cached.borrow_mut().take().filter(|(x, _, _)| x == theta);
        if let Some((_, f, g)) = hit {
            if !on_iter(gradients.get(), f) {
                cancelled.set(true);
            }
            return scaled(steps.gradient(theta, &g));
        }
        let w = steps.weights(theta);
        match objective.evaluate(&w, true) {
            Ok((f, Some(g))) => {
                if !on_iter(gradients.get(), f) {
                    cancelled.set(true);
                }
                scaled(steps.gradient(theta, &g))
            }
            Ok(_) => vec![0.0; theta.len()],
            Err(e) => {
                *failure.borrow_mut() = Some(e);
                vec![f64::NAN; theta.len()]
            }
        }
    };
    let result = rcompat_lbfgsb::optim_lbfgsb_with_gradient(theta0, bounds, value, grad, control);
    if cancelled.get() {
        return Err(ReduceError::Cancelled);
    }
    if let Some(e) = failure.into_inner() {
        return Err(e);
    }
    let message = match &result {
        Ok(r) => r.message.clone(),
        Err(e) => format!("{e:?}"),
    };
    let (f_best, w_best) = best.into_inner();
    Ok(WeightRun {
        f_best,
        w_best,
        counts: RunCounts {
            evaluations: evaluations.get(),
            gradients: gradients.get(),
        },
        message,
    })
}
