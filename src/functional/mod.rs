//! Functional data (paper eq. 1): every dimension of an aligned clip becomes a cubic B-spline
//! with equally spaced, clamped knots on [0, 1], fitted by least squares.

mod basis;
mod fit;
mod knee;

pub use basis::BSplineBasis;
pub use fit::{FitError, SplineFitter};
pub use knee::{KneeChoice, choose_basis_size};
