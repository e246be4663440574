//! The one list of the explorer's background jobs. Every job is started through
//! [`JobRegistry::spawn`] and stays listed while its [`Job`] handle lives (until its result is
//! collected or it is abandoned), so "is anything running", "cancel everything", the progress
//! list and the status line cannot disagree about which jobs exist.

use std::sync::{Arc, Mutex};

use super::{Job, JobProgress};

/// What a job is for (one per feature that starts jobs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum JobKind {
    /// Loading or building a database, or opening files and folders.
    Database,
    /// A model build.
    Model,
    /// Fig. 3 error curves.
    Curves,
    /// Fig. 4 latent maps.
    Latent,
    /// Constrained synthesis of one sample.
    Synthesis,
    /// A walk along waypoints.
    Walk,
    /// Exports, model files and database descriptions.
    File,
    /// Loading a whole source take.
    Take,
    /// A native file dialog.
    Dialog,
}

impl JobKind {
    pub const ALL: [JobKind; 9] = [
        JobKind::Database,
        JobKind::Model,
        JobKind::Curves,
        JobKind::Latent,
        JobKind::Synthesis,
        JobKind::Walk,
        JobKind::File,
        JobKind::Take,
        JobKind::Dialog,
    ];
}

/// One running job as the status line and the progress list show it.
#[derive(Clone)]
pub struct JobStatus {
    pub kind: JobKind,
    pub name: String,
    pub progress: Arc<JobProgress>,
    pub started: std::time::Instant,
}

impl JobStatus {
    /// "name — stage (42 %), 12 s".
    pub fn describe(&self) -> String {
        let stage = self.progress.stage();
        let fraction = self.progress.fraction();
        let mut text = self.name.clone();
        if !stage.is_empty() {
            text.push_str(&format!(" — {stage}"));
        }
        if fraction > 0.0 {
            text.push_str(&format!(" ({:.0} %)", fraction * 100.0));
        }
        text.push_str(&format!(", {:.0} s", self.started.elapsed().as_secs_f64()));
        text
    }
}

#[derive(Default)]
struct Entries {
    next: u64,
    live: Vec<(u64, JobStatus)>,
}

/// The explorer's jobs (cheap to clone: clones share the list).
#[derive(Clone, Default)]
pub struct JobRegistry {
    entries: Arc<Mutex<Entries>>,
    ctx: Option<egui::Context>,
}

/// A job's place in the registry; removing it is the handle's drop.
pub(super) struct Entry {
    id: u64,
    entries: Arc<Mutex<Entries>>,
}

impl Entry {
    pub(super) fn remove(self) {
        if let Ok(mut e) = self.entries.lock() {
            e.live.retain(|(id, _)| *id != self.id);
        }
    }
}

impl JobRegistry {
    /// A registry whose jobs repaint `ctx` on progress and completion.
    pub fn new(ctx: Option<egui::Context>) -> JobRegistry {
        JobRegistry {
            entries: Arc::default(),
            ctx,
        }
    }

    /// Starts `work` on a background thread and lists it until its handle is dropped.
    pub fn spawn<T: Send + 'static>(
        &self,
        kind: JobKind,
        name: impl Into<String>,
        ctx: Option<&egui::Context>,
        work: impl FnOnce(&JobProgress) -> Result<T, super::AppError> + Send + 'static,
    ) -> Job<T> {
        let mut job = Job::spawn(name, ctx.or(self.ctx.as_ref()), work);
        if let Ok(mut e) = self.entries.lock() {
            let id = e.next;
            e.next += 1;
            e.live.push((
                id,
                JobStatus {
                    kind,
                    name: job.name.clone(),
                    progress: job.progress.clone(),
                    started: job.started,
                },
            ));
            job.entry = Some(Entry {
                id,
                entries: self.entries.clone(),
            });
        }
        job
    }

    /// The jobs listed now, oldest first.
    pub fn list(&self) -> Vec<JobStatus> {
        self.entries
            .lock()
            .map(|e| e.live.iter().map(|(_, s)| s.clone()).collect())
            .unwrap_or_default()
    }

    pub fn any_running(&self) -> bool {
        self.entries.lock().is_ok_and(|e| !e.live.is_empty())
    }

    /// Whether a job of `kind` is listed.
    pub fn running(&self, kind: JobKind) -> bool {
        self.entries
            .lock()
            .is_ok_and(|e| e.live.iter().any(|(_, s)| s.kind == kind))
    }

    /// Cancels every listed job; each leaves the list when its work has returned and its
    /// result (an error) is collected.
    pub fn cancel_all(&self) {
        for s in self.list() {
            s.progress.cancel();
        }
    }

    /// Cancels the listed jobs of `kind`.
    pub fn cancel(&self, kind: JobKind) {
        for s in self.list().into_iter().filter(|s| s.kind == kind) {
            s.progress.cancel();
        }
    }

    /// One line for the menu bar: the newest job and how many others run.
    pub fn status_line(&self) -> Option<String> {
        let list = self.list();
        let newest = list.last()?;
        let others = list.len() - 1;
        Some(match others {
            0 => newest.describe(),
            n => format!("{} (+{n} more)", newest.describe()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::jobs::poll;

    #[test]
    fn a_job_is_listed_until_collected_and_cancel_ends_it() {
        let registry = JobRegistry::default();
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let mut slow = Some(registry.spawn(JobKind::Model, "slow", None, move |p| {
            // Runs until cancelled (or the test drops the sender).
            while !crate::progress::Progress::is_cancelled(p) {
                if rx.try_recv().is_ok() {
                    break;
                }
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            Ok(())
        }));
        assert!(registry.running(JobKind::Model));
        assert!(!registry.running(JobKind::Walk));
        assert_eq!(registry.list().len(), 1);
        assert!(registry.status_line().unwrap().starts_with("slow"));
        registry.cancel_all();
        let result = loop {
            if let Some((_, _, r)) = poll(&mut slow) {
                break r;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        };
        // The work returned Ok after noticing the cancel: dropped for an error.
        assert!(
            matches!(result, Err(crate::app::AppError::Cancelled)),
            "{result:?}"
        );
        assert!(!registry.any_running());
        assert!(registry.status_line().is_none());
        drop(tx);
    }
}
