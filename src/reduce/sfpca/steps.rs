//! The variables of the eq. 7 weight fit's L-BFGS-B runs ([`WeightSteps`]): the weights or
//! their logarithms, one per feature dimension or shared per joint ([`WeightSharing`]).

use super::params::WeightSharing;
use super::study::{LOG_STEP_BOX, WeightSteps};
use crate::motion::features::{Feature, joints_of_dims, quat_range};

/// The optimizer's variables θ of one run ([`WeightSteps`]): the shared weights or their
/// logarithms.
pub(super) struct StepVariables {
    pub steps: WeightSteps,
    pub sharing: WeightSharing,
    pub d: usize,
}

impl StepVariables {
    /// θ at the weights `w0` and its bounds: every weight at least `lower_bound`; in log steps
    /// also within [`LOG_STEP_BOX`] of `w0`.
    pub fn start(&self, w0: &[f64], lower_bound: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let theta = compress(w0, self.sharing);
        let np = theta.len();
        match self.steps {
            WeightSteps::Linear => (theta, vec![lower_bound; np], vec![f64::INFINITY; np]),
            WeightSteps::Log => {
                let theta: Vec<f64> = theta.iter().map(|w| w.max(lower_bound).ln()).collect();
                let reach = LOG_STEP_BOX.ln();
                let lower = theta
                    .iter()
                    .map(|t| (t - reach).max(lower_bound.ln()))
                    .collect();
                let upper = theta.iter().map(|t| t + reach).collect();
                (theta, lower, upper)
            }
        }
    }

    /// The per-dimension weights at θ.
    pub fn weights(&self, theta: &[f64]) -> Vec<f64> {
        match self.steps {
            WeightSteps::Linear => expand(theta, self.sharing, self.d),
            WeightSteps::Log => {
                let w: Vec<f64> = theta.iter().map(|t| t.exp()).collect();
                expand(&w, self.sharing, self.d)
            }
        }
    }

    /// The gradient in θ from the per-dimension gradient `g` (chain rule: `∂f/∂θ = w ∂f/∂w`
    /// in log steps).
    pub fn gradient(&self, theta: &[f64], g: &[f64]) -> Vec<f64> {
        let shared = reduce_gradient(g, self.sharing);
        match self.steps {
            WeightSteps::Linear => shared,
            WeightSteps::Log => shared.iter().zip(theta).map(|(g, t)| g * t.exp()).collect(),
        }
    }
}

/// Maps optimizer parameters to per-dimension weights.
fn expand(theta: &[f64], sharing: WeightSharing, d: usize) -> Vec<f64> {
    match sharing {
        WeightSharing::PerDimension => theta.to_vec(),
        WeightSharing::PerJoint => (0..d).map(|i| theta[Feature::of(i).group()]).collect(),
    }
}

fn reduce_gradient(g: &[f64], sharing: WeightSharing) -> Vec<f64> {
    match sharing {
        WeightSharing::PerDimension => g.to_vec(),
        WeightSharing::PerJoint => {
            let mut out = vec![0.0; 1 + joints_of_dims(g.len())];
            for (i, v) in g.iter().enumerate() {
                out[Feature::of(i).group()] += v;
            }
            out
        }
    }
}

fn compress(w: &[f64], sharing: WeightSharing) -> Vec<f64> {
    match sharing {
        WeightSharing::PerDimension => w.to_vec(),
        WeightSharing::PerJoint => {
            let mut out = vec![w[0]];
            out.extend((0..joints_of_dims(w.len())).map(|j| w[quat_range(j).start]));
            out
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Log steps: θ = ln w round-trips, the gradient is `w ∂f/∂w` (summed over a joint's
    /// weights when they are shared), and the box is a factor [`LOG_STEP_BOX`] either way of
    /// the start, cut at the lower bound.
    #[test]
    fn log_steps_map_weights_gradients_and_bounds() {
        let w0 = [2.0, 2.0, 2.0, 0.5, 0.5, 0.5, 0.5, 3e-4, 3e-4, 3e-4, 3e-4];
        let g = [1.0, -2.0, 0.5, 4.0, 1.0, 0.0, -1.0, 10.0, 0.0, 0.0, 0.0];
        for sharing in [WeightSharing::PerDimension, WeightSharing::PerJoint] {
            let log = StepVariables {
                steps: WeightSteps::Log,
                sharing,
                d: w0.len(),
            };
            let (theta, lower, upper) = log.start(&w0, 1e-4);
            for (a, b) in log.weights(&theta).iter().zip(&w0) {
                assert!((a - b).abs() <= 1e-12 * b, "{a} against {b}");
            }
            let linear = StepVariables {
                steps: WeightSteps::Linear,
                ..log
            };
            let (v, _, _) = linear.start(&w0, 1e-4);
            let shared = linear.gradient(&v, &g);
            for ((gl, gw), t) in log.gradient(&theta, &g).iter().zip(&shared).zip(&theta) {
                assert!((gl - gw * t.exp()).abs() <= 1e-12 * gw.abs().max(1.0));
            }
            for ((t, lo), hi) in theta.iter().zip(&lower).zip(&upper) {
                assert!((hi - t - LOG_STEP_BOX.ln()).abs() < 1e-12);
                let expected = (t - LOG_STEP_BOX.ln()).max(1e-4f64.ln());
                assert!((lo - expected).abs() < 1e-12, "{lo} against {expected}");
            }
            // 3e-4 / 100 is below the lower bound: cut there.
            assert!((lower.last().unwrap() - 1e-4f64.ln()).abs() < 1e-12);
        }
    }
}
