//! Progress reports and cancellation for long work: the CLI draws bars, the GUI shows progress
//! bars and a Cancel button, tests ignore them.

/// Receives progress from a long computation and tells it whether to stop.
pub trait Progress: Sync {
    /// `done` of `total` units of `stage` are finished.
    fn report(&self, _stage: &str, _done: usize, _total: usize) {}
    /// An optimizer finished `iteration` with this objective value (SFPCA, synthesis).
    fn objective(&self, _iteration: usize, _value: f64) {}
    /// Polled between units of work; `true` stops the computation with a `Cancelled` error.
    fn is_cancelled(&self) -> bool {
        false
    }
}

/// A [`Progress`] that ignores everything.
pub struct NoProgress;
impl Progress for NoProgress {}
