//! Background jobs: long work (database builds, model fits, t-SNE, synthesis, file I/O) runs on
//! its own thread, reports progress through a [`JobProgress`] and can be cancelled. Every job
//! is started through one [`JobRegistry`], from which "is anything running", "cancel
//! everything", the progress list and the status line are derived.
//!
//! A job's result goes back to its owner (the explorer's state) by one path: the job is started
//! with what to do with its result ([`JobRegistry::spawn_for`]); when its work returns, the
//! registry queues that as a delivery, and the owner applies the deliveries in order on its own
//! thread ([`JobRegistry::deliver_to`]). A job whose [`Ticket`] is dropped first is abandoned:
//! its delivery is never applied.
//!
//! ```
//! use motion_atlas::app::jobs::{JobKind, JobRegistry, Ticket};
//! #[derive(Default)]
//! struct Sums {
//!     total: i32,
//!     job: Option<Ticket>,
//! }
//! let registry = JobRegistry::default();
//! let mut sums = Sums::default();
//! sums.job = Some(registry.spawn_for(JobKind::File, "add", |_| Ok(1 + 1), |s: &mut Sums, done| {
//!     s.job = None;
//!     s.total += done.result.unwrap_or(0);
//! }));
//! assert!(registry.any_running());
//! while sums.job.is_some() {
//!     registry.deliver_to(&mut sums);
//! }
//! assert_eq!(sums.total, 2);
//! assert!(!registry.any_running()); // delivered jobs leave the registry
//! ```

mod registry;

pub use registry::{JobKind, JobRegistry, JobStatus, Outbox};

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use super::AppError;
use crate::progress::Progress;

/// Progress shared between a job's thread and the UI.
#[derive(Default)]
pub struct JobProgress {
    stage: Mutex<String>,
    done: AtomicUsize,
    total: AtomicUsize,
    iteration: AtomicUsize,
    /// f64 bits of the last objective value.
    objective: AtomicU64,
    cancelled: AtomicBool,
    /// Set by the job's thread when its work has returned.
    finished: AtomicBool,
    /// Repaints the UI when progress is reported.
    ctx: Mutex<Option<egui::Context>>,
}

impl JobProgress {
    fn repaint(&self) {
        if let Some(ctx) = self.ctx.lock().ok().and_then(|c| c.clone()) {
            ctx.request_repaint();
        }
    }

    pub fn stage(&self) -> String {
        self.stage.lock().map(|s| s.clone()).unwrap_or_default()
    }

    /// Fraction done in 0..=1.
    pub fn fraction(&self) -> f32 {
        let total = self.total.load(Ordering::Relaxed);
        if total == 0 {
            0.0
        } else {
            self.done.load(Ordering::Relaxed) as f32 / total as f32
        }
    }

    /// The optimizer's last iteration and objective, if it reported any.
    pub fn optimizer(&self) -> Option<(usize, f64)> {
        let i = self.iteration.load(Ordering::Relaxed);
        (i > 0).then(|| (i, f64::from_bits(self.objective.load(Ordering::Relaxed))))
    }

    pub fn cancel(&self) {
        self.cancelled.store(true, Ordering::Relaxed);
        self.repaint();
    }

    pub fn is_cancelled(&self) -> bool {
        self.cancelled.load(Ordering::Relaxed)
    }

    /// Whether the job's thread has returned (its work is over, collected or not).
    pub fn thread_finished(&self) -> bool {
        self.finished.load(Ordering::Acquire)
    }
}

impl Progress for JobProgress {
    fn report(&self, stage: &str, done: usize, total: usize) {
        if let Ok(mut s) = self.stage.lock()
            && s.as_str() != stage
        {
            *s = stage.to_string();
        }
        self.done.store(done, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
        self.repaint();
    }

    fn objective(&self, iteration: usize, value: f64) {
        self.objective.store(value.to_bits(), Ordering::Relaxed);
        self.iteration.store(iteration, Ordering::Relaxed);
        self.repaint();
    }

    fn is_cancelled(&self) -> bool {
        JobProgress::is_cancelled(self)
    }
}

/// What a job's work returned, handed to its owner with the job's name and running time. A
/// cancelled job's work returns early with its own error (what was done, say); should it finish
/// anyway, its value is replaced by a "cancelled" error, so that nothing a cancelled job
/// computed is applied.
pub struct Finished<T> {
    pub name: String,
    pub seconds: f64,
    pub result: Result<T, AppError>,
}

/// The owner's handle on a running job: its name and progress for the panels, and its place in
/// the registry. Dropping it abandons the job (it leaves the list, and its result is dropped).
pub struct Ticket {
    pub name: String,
    pub progress: Arc<JobProgress>,
    started: std::time::Instant,
    /// The registry entry, removed on drop.
    entry: Option<registry::Entry>,
}

impl Drop for Ticket {
    fn drop(&mut self) {
        if let Some(entry) = self.entry.take() {
            entry.remove();
        }
    }
}

impl Ticket {
    /// Whether the job's work has returned (its result may not be delivered yet).
    pub fn is_finished(&self) -> bool {
        self.progress.thread_finished()
    }

    pub fn seconds(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }
}

/// Runs `work` on a new thread named after the job; `finish` gets its result (a panic in the
/// work becomes [`AppError::Panicked`]: a bug, but it must not take the UI down with it).
fn run_on_thread<T: Send + 'static>(
    name: &str,
    progress: Arc<JobProgress>,
    work: impl FnOnce(&JobProgress) -> Result<T, AppError> + Send + 'static,
    finish: impl FnOnce(Result<T, AppError>) + Send + 'static,
) {
    std::thread::Builder::new()
        .name(format!("job: {name}"))
        .spawn(move || {
            let outcome =
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(&progress)))
                    .unwrap_or_else(|_| Err(AppError::Panicked));
            finish(outcome);
            progress.finished.store(true, Ordering::Release);
            progress.repaint();
        })
        .expect("spawn a job thread");
}
