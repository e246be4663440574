//! Background jobs: long work (database builds, model fits, t-SNE, synthesis) runs on its own
//! thread; the UI polls a [`Job`] every frame for progress and the result, and can cancel it.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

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
        self.cancelled.load(Ordering::Relaxed)
    }
}

/// A computation running on a background thread.
pub struct Job<T> {
    pub name: String,
    pub progress: Arc<JobProgress>,
    result: Arc<Mutex<Option<Result<T, String>>>>,
    started: std::time::Instant,
}

impl<T: Send + 'static> Job<T> {
    /// Starts `work` on a new thread. `ctx` (if any) is repainted on progress and completion.
    pub fn spawn(
        name: impl Into<String>,
        ctx: Option<&egui::Context>,
        work: impl FnOnce(&JobProgress) -> Result<T, String> + Send + 'static,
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
                    .unwrap_or_else(|_| Err("internal error (the job panicked)".to_string()));
                if let Ok(mut slot) = r.lock() {
                    *slot = Some(outcome);
                }
                p.repaint();
            })
            .expect("spawn a job thread");
        Job {
            name,
            progress,
            result,
            started: std::time::Instant::now(),
        }
    }

    /// The result once the job has finished (taken: later calls return `None`).
    pub fn take_result(&self) -> Option<Result<T, String>> {
        self.result.lock().ok().and_then(|mut r| r.take())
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
) -> Option<(K, String, f64, Result<T, String>)> {
    let (key, job) = slot.as_ref()?;
    let key = *key;
    let result = job.take_result()?;
    let (name, seconds) = (job.name.clone(), job.seconds());
    *slot = None;
    Some((key, name, seconds, result))
}

/// Polls `slot`: when its job has finished, clears the slot and returns the result.
pub fn poll<T: Send + 'static>(
    slot: &mut Option<Job<T>>,
) -> Option<(String, f64, Result<T, String>)> {
    let job = slot.as_ref()?;
    let result = job.take_result()?;
    let (name, seconds) = (job.name.clone(), job.seconds());
    *slot = None;
    Some((name, seconds, result))
}
