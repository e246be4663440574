//! Background jobs: long work (database builds, model fits, t-SNE, synthesis, file I/O) runs on
//! its own thread; the UI polls a [`Job`] every frame for progress and the result, and can
//! cancel it. Every job is started through one [`JobRegistry`], from which "is anything
//! running", "cancel everything", the progress list and the status line are derived.
//!
//! ```
//! use motion_atlas::app::jobs::{JobKind, JobRegistry, poll};
//! let registry = JobRegistry::default();
//! let mut slot = Some(registry.spawn(JobKind::File, "add", None, |_| Ok(1 + 1)));
//! assert!(registry.any_running());
//! let result = loop {
//!     if let Some((_, _, r)) = poll(&mut slot) {
//!         break r;
//!     }
//! };
//! assert_eq!(result.ok(), Some(2));
//! assert!(!registry.any_running()); // collected jobs leave the registry
//! ```

mod registry;

pub use registry::{JobKind, JobRegistry, JobStatus};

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

/// A computation running on a background thread. Dropping the handle (after its result is
/// taken, or to abandon it) takes it off the registry it was started from.
pub struct Job<T> {
    pub name: String,
    pub progress: Arc<JobProgress>,
    result: Arc<Mutex<Option<Result<T, AppError>>>>,
    started: std::time::Instant,
    /// The registry entry, removed on drop.
    entry: Option<registry::Entry>,
}

impl<T> Drop for Job<T> {
    fn drop(&mut self) {
        if let Some(entry) = self.entry.take() {
            entry.remove();
        }
    }
}

impl<T: Send + 'static> Job<T> {
    /// Starts `work` on a new thread, outside any registry (the explorer starts its jobs
    /// through [`JobRegistry::spawn`]). `ctx` (if any) is repainted on progress and completion.
    pub fn spawn(
        name: impl Into<String>,
        ctx: Option<&egui::Context>,
        work: impl FnOnce(&JobProgress) -> Result<T, AppError> + Send + 'static,
    ) -> Job<T> {
        let progress = Arc::new(JobProgress::default());
        if let Ok(mut c) = progress.ctx.lock() {
            *c = ctx.cloned();
        }
        let result = Arc::new(Mutex::new(None));
        let (p, r) = (progress.clone(), result.clone());
        let name = name.into();
        std::thread::Builder::new()
            .name(format!("job: {name}"))
            .spawn(move || {
                // A panic in the work is a bug, but it must not take the UI down with it.
                let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(&p)))
                    .unwrap_or_else(|_| Err(AppError::Panicked));
                if let Ok(mut slot) = r.lock() {
                    *slot = Some(outcome);
                }
                p.finished.store(true, Ordering::Release);
                p.repaint();
            })
            .expect("spawn a job thread");
        Job {
            name,
            progress,
            result,
            started: std::time::Instant::now(),
            entry: None,
        }
    }

    /// The result once the job's work has returned (taken: later calls return `None`). A
    /// cancelled job's work returns early with its own error (what was done, say); should it
    /// finish anyway, its value is dropped for a "cancelled" error, so that nothing a
    /// cancelled job computed is applied.
    pub fn take_result(&self) -> Option<Result<T, AppError>> {
        let result = self.result.lock().ok().and_then(|mut r| r.take())?;
        Some(match result {
            Ok(_) if self.progress.is_cancelled() => Err(AppError::Cancelled),
            other => other,
        })
    }

    pub fn is_finished(&self) -> bool {
        self.result.lock().map(|r| r.is_some()).unwrap_or(true)
    }

    pub fn seconds(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }
}

/// [`poll`] for a job kept with a key (what it was started for).
pub fn poll_keyed<K: Copy, T: Send + 'static>(
    slot: &mut Option<(K, Job<T>)>,
) -> Option<(K, String, f64, Result<T, AppError>)> {
    let (key, job) = slot.as_ref()?;
    let key = *key;
    let result = job.take_result()?;
    let (name, seconds) = (job.name.clone(), job.seconds());
    *slot = None;
    Some((key, name, seconds, result))
}

/// [`poll_keyed`] into a cache: a finished job's value is stored under its key; its error
/// comes back (named after the job) for the log.
pub fn poll_into<K: Copy + Eq + std::hash::Hash, T: Send + 'static>(
    slot: &mut Option<(K, Job<T>)>,
    cache: &mut std::collections::HashMap<K, T>,
) -> Option<Result<(), AppError>> {
    Some(match poll_keyed(slot)? {
        (key, _, _, Ok(value)) => {
            cache.insert(key, value);
            Ok(())
        }
        (_, name, _, Err(e)) => Err(e.within(name)),
    })
}

/// Polls `slot`: when its job has finished, clears the slot and returns the result.
pub fn poll<T: Send + 'static>(
    slot: &mut Option<Job<T>>,
) -> Option<(String, f64, Result<T, AppError>)> {
    let job = slot.as_ref()?;
    let result = job.take_result()?;
    let (name, seconds) = (job.name.clone(), job.seconds());
    *slot = None;
    Some((name, seconds, result))
}
