//! GPy's `Logexp` transform, which keeps positive parameters positive for the optimizer.

/// GPy's `Logexp` transform of positive parameters: x = ln(1 + eᶿ).
pub(super) fn logexp(t: f64) -> f64 {
    if t > 36.0 { t } else { t.exp().ln_1p() }
}

pub(super) fn logexp_inverse(x: f64) -> f64 {
    if x > 36.0 { x } else { x.exp_m1().ln() }
}

pub(super) fn logexp_slope(t: f64) -> f64 {
    1.0 / (1.0 + (-t).exp())
}
