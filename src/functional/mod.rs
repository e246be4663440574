//! Functional data (paper eq. 1): every dimension of an aligned clip becomes a cubic B-spline
//! with equally spaced, clamped knots on [0, 1], fitted by least squares.

mod basis;
mod fit;
mod knee;
mod warp;

pub use basis::BSplineBasis;
pub use fit::{FitError, SplineFitter};
pub use knee::{KneeChoice, choose_basis_size};
pub use warp::{WARP_FRAMES_PER_SPAN, WARP_MIN_PACE, smooth_warp, warp_basis_size};
