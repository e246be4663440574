//! The objective GPy minimizes and its L-BFGS-B minimization, the positive parameters through
//! GPy's Logexp transform.

use super::bound::{Observations, bound};
use super::logexp::{logexp, logexp_inverse, logexp_slope};
use super::params::GplvmParameters;
use super::prior::DiscriminativePrior;
use crate::progress::Progress;
use crate::reduce::ReduceError;

/// The objective GPy minimizes: minus the bound, minus the log prior of the latent means.
pub fn objective(
    obs: &Observations,
    params: &GplvmParameters,
    prior: Option<(&DiscriminativePrior, &[f64])>,
    gradient: Option<(&mut [f64], &mut [f64])>,
) -> Result<f64, ReduceError> {
    let bad = |e: super::BoundError| ReduceError::Optimizer(e.to_string());
    match gradient {
        None => {
            let f = bound(obs, params, None).map_err(bad)?;
            let lp = match prior {
                Some((p, lamda)) => p
                    .log_density(&params.mean, lamda, None)
                    .ok_or_else(|| ReduceError::Optimizer("the prior's S_b is singular".into()))?,
                None => 0.0,
            };
            Ok(-(f + lp))
        }
        Some((g, gl)) => {
            let f = bound(obs, params, Some(g)).map_err(bad)?;
            gl.iter_mut().for_each(|v| *v = 0.0);
            let lp = match prior {
                Some((p, lamda)) => {
                    let nq = params.mean.len();
                    p.log_density(&params.mean, lamda, Some((&mut g[..nq], gl)))
                        .ok_or_else(|| {
                            ReduceError::Optimizer("the prior's S_b is singular".into())
                        })?
                }
                None => 0.0,
            };
            g.iter_mut().for_each(|v| *v = -*v);
            gl.iter_mut().for_each(|v| *v = -*v);
            Ok(-(f + lp))
        }
    }
}

/// The fitted parameters, the prior's λ, the initial and final objectives, iterations and
/// evaluations.
pub type Optimized = (GplvmParameters, Vec<f64>, f64, f64, usize, usize);

/// L-BFGS-B on the objective, positive parameters through GPy's Logexp transform.
pub fn optimize(
    obs: &Observations,
    start: GplvmParameters,
    prior: Option<&DiscriminativePrior>,
    max_iterations: usize,
    progress: &dyn Progress,
) -> Result<Optimized, ReduceError> {
    let q = start.dims;
    let positive = start.positive_mask();
    let np = positive.len();
    let with_prior = prior.is_some();
    let to_theta = |x: &[f64], lamda: &[f64]| -> Vec<f64> {
        let mut t: Vec<f64> = x
            .iter()
            .zip(&positive)
            .map(|(v, pos)| if *pos { logexp_inverse(*v) } else { *v })
            .collect();
        t.extend(lamda);
        t
    };
    let split = |t: &[f64]| -> (GplvmParameters, Vec<f64>) {
        let x: Vec<f64> = t[..np]
            .iter()
            .zip(&positive)
            // Logexp underflows to 0 far below zero: keep positive values representable.
            .map(|(v, pos)| {
                if *pos {
                    logexp(*v).max(f64::MIN_POSITIVE)
                } else {
                    *v
                }
            })
            .collect();
        (start.from_vector(&x), t[np..].to_vec())
    };
    let lamda0 = if with_prior { vec![1.0; q] } else { Vec::new() };
    let theta0 = to_theta(&start.to_vector(), &lamda0);
    let eval = |t: &[f64], want: bool| -> Result<(f64, Vec<f64>), ReduceError> {
        let (params, lamda) = split(t);
        let pr = prior.map(|p| (p, lamda.as_slice()));
        if !want {
            return Ok((objective(obs, &params, pr, None)?, Vec::new()));
        }
        let mut g = vec![0.0; np];
        let mut gl = vec![0.0; lamda.len()];
        let f = objective(obs, &params, pr, Some((&mut g, &mut gl)))?;
        for i in 0..np {
            if positive[i] {
                g[i] *= logexp_slope(t[i]);
            }
        }
        g.extend(gl);
        Ok((f, g))
    };
    let f0 = eval(&theta0, false)?.0;
    let total = theta0.len();
    let bounds =
        rcompat_lbfgsb::Bounds::new(vec![f64::NEG_INFINITY; total], vec![f64::INFINITY; total])
            .map_err(|e| ReduceError::Optimizer(format!("{e:?}")))?;
    let mut control = rcompat_lbfgsb::OptimControl::default_for_dimension(total);
    control.maxit = max_iterations;
    // scipy's memory (10) and gradient tolerance; no relative-reduction stop, since the
    // objective is only accurate to about 1e-9 relative (the bound subtracts terms of order
    // β tr(YᵀY)): the evaluation budget ends the run, as it does GPy's.
    control.lmm = 10;
    control.pgtol = 1e-5;
    control.factr = 0.0;
    let cancelled = std::cell::Cell::new(false);
    let evaluations = std::cell::Cell::new(0usize);
    let iterations = std::cell::Cell::new(0usize);
    let best = std::cell::RefCell::new((f0, theta0.clone()));
    let cached: std::cell::RefCell<Option<(Vec<f64>, Vec<f64>)>> = std::cell::RefCell::new(None);
    let value = |t: &[f64]| -> f64 {
        if cancelled.get() || evaluations.get() >= max_iterations {
            cancelled.set(true);
            return f64::NAN;
        }
        evaluations.set(evaluations.get() + 1);
        match eval(t, true) {
            Ok((f, g)) => {
                *cached.borrow_mut() = Some((t.to_vec(), g));
                let mut b = best.borrow_mut();
                if f < b.0 {
                    *b = (f, t.to_vec());
                }
                f
            }
            // Outside the domain (a factorization failed): a large finite value makes the
            // line search step back instead of stopping the optimizer.
            Err(_) => best.borrow().0.abs() * 10.0 + 1e10,
        }
    };
    let grad = |t: &[f64]| -> Vec<f64> {
        iterations.set(iterations.get() + 1);
        progress.objective(iterations.get(), best.borrow().0);
        if progress.is_cancelled() {
            cancelled.set(true);
        }
        let g = match cached.borrow_mut().take() {
            Some((x, g)) if x == t => g,
            _ => eval(t, true)
                .map(|(_, g)| g)
                .unwrap_or_else(|_| vec![0.0; t.len()]),
        };
        // A non-finite entry (an overflow at the edge of the domain) reads as flat.
        g.into_iter()
            .map(|v| if v.is_finite() { v } else { 0.0 })
            .collect()
    };
    // L-BFGS-B; when it stops early (a line search that cannot make progress), it starts again
    // from the best point with a fresh memory, until the evaluations are spent or a restart
    // gains nothing.
    let mut from = theta0;
    loop {
        let before = best.borrow().0;
        let result = rcompat_lbfgsb::optim_lbfgsb_with_gradient(
            from,
            bounds.clone(),
            &value,
            &grad,
            control.clone(),
        );
        let after = best.borrow().0;
        let converged = result
            .as_ref()
            .is_ok_and(|r| r.message.starts_with("CONVERGENCE"));
        if converged
            || cancelled.get()
            || progress.is_cancelled()
            || evaluations.get() + 2 >= max_iterations
            || after >= before - 1e-9 * before.abs()
        {
            break;
        }
        from = best.borrow().1.clone();
    }
    if progress.is_cancelled() {
        return Err(ReduceError::Cancelled);
    }
    let (f, t) = best.into_inner();
    let (params, lamda) = split(&t);
    Ok((params, lamda, f0, f, iterations.get(), evaluations.get()))
}
