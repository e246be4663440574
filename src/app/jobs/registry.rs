//! The one list of the explorer's background jobs, and the one path from a finished job to its
//! owner. Every job is started through [`JobRegistry::spawn_for`] and stays listed until its
//! result is delivered or its [`Ticket`] is dropped, so "is anything running", "cancel
//! everything", the progress list and the status line cannot disagree about which jobs exist.

use std::any::Any;
use std::collections::VecDeque;
use std::marker::PhantomData;
use std::sync::{Arc, Mutex};

use super::{AppError, Finished, JobProgress, Ticket, run_on_thread};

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

/// A job's result (or one of its intermediate results) waiting for its owner: an
/// `Apply<S>`, boxed as `Any` so that the registry need not name the owner's type.
struct Delivery {
    id: u64,
    /// The job's final result: applying it takes the job off the list.
    last: bool,
    apply: Box<dyn Any + Send>,
}

/// What a delivery does to its owner.
type Apply<S> = Box<dyn FnOnce(&mut S) + Send>;

#[derive(Default)]
struct Entries {
    next: u64,
    live: Vec<(u64, JobStatus)>,
    queued: VecDeque<Delivery>,
}

/// The explorer's jobs (cheap to clone: clones share the list).
#[derive(Clone, Default)]
pub struct JobRegistry {
    entries: Arc<Mutex<Entries>>,
    ctx: Option<egui::Context>,
}

/// A job's place in the registry; removing it (the ticket's drop) also drops whatever the job
/// had queued for its owner.
pub(super) struct Entry {
    id: u64,
    entries: Arc<Mutex<Entries>>,
}

impl Entry {
    pub(super) fn remove(self) {
        if let Ok(mut e) = self.entries.lock() {
            e.live.retain(|(id, _)| *id != self.id);
            e.queued.retain(|d| d.id != self.id);
        }
    }
}

/// A running job's way to hand its owner results before its last (each live re-solve, say).
pub struct Outbox<S> {
    id: u64,
    entries: Arc<Mutex<Entries>>,
    ctx: Option<egui::Context>,
    owner: PhantomData<fn(&mut S)>,
}

impl<S> Clone for Outbox<S> {
    fn clone(&self) -> Self {
        Outbox {
            id: self.id,
            entries: self.entries.clone(),
            ctx: self.ctx.clone(),
            owner: PhantomData,
        }
    }
}

impl<S: 'static> Outbox<S> {
    /// Queues `apply` for the owner; nothing is queued once the job has been abandoned.
    pub fn send(&self, apply: impl FnOnce(&mut S) + Send + 'static) {
        self.push(false, Box::new(apply));
    }

    fn push(&self, last: bool, apply: Apply<S>) {
        if let Ok(mut e) = self.entries.lock()
            && e.live.iter().any(|(id, _)| *id == self.id)
        {
            e.queued.push_back(Delivery {
                id: self.id,
                last,
                apply: Box::new(apply),
            });
        }
        if let Some(ctx) = &self.ctx {
            ctx.request_repaint();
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

    /// Starts `work` on a background thread; when it returns, `done` is queued for the owner
    /// `S` (see [`JobRegistry::deliver_to`]). The job is listed until then, or until the
    /// returned ticket is dropped (which abandons it).
    pub fn spawn_for<S: 'static, T: Send + 'static>(
        &self,
        kind: JobKind,
        name: impl Into<String>,
        work: impl FnOnce(&JobProgress) -> Result<T, AppError> + Send + 'static,
        done: impl FnOnce(&mut S, Finished<T>) + Send + 'static,
    ) -> Ticket {
        self.spawn_streaming(kind, name, |progress, _| work(progress), done)
    }

    /// [`JobRegistry::spawn_for`] for work that also hands results over while it runs,
    /// through its [`Outbox`].
    pub fn spawn_streaming<S: 'static, T: Send + 'static>(
        &self,
        kind: JobKind,
        name: impl Into<String>,
        work: impl FnOnce(&JobProgress, &Outbox<S>) -> Result<T, AppError> + Send + 'static,
        done: impl FnOnce(&mut S, Finished<T>) + Send + 'static,
    ) -> Ticket {
        let name = name.into();
        let progress = Arc::new(JobProgress::default());
        if let Ok(mut c) = progress.ctx.lock() {
            c.clone_from(&self.ctx);
        }
        let started = std::time::Instant::now();
        let id = {
            let mut e = self.entries.lock().unwrap_or_else(|p| p.into_inner());
            let id = e.next;
            e.next += 1;
            e.live.push((
                id,
                JobStatus {
                    kind,
                    name: name.clone(),
                    progress: progress.clone(),
                    started,
                },
            ));
            id
        };
        let outbox = Outbox {
            id,
            entries: self.entries.clone(),
            ctx: self.ctx.clone(),
            owner: PhantomData,
        };
        let (job_name, cancelled) = (name.clone(), progress.clone());
        run_on_thread(
            &name,
            progress.clone(),
            {
                let outbox = outbox.clone();
                move |p| work(p, &outbox)
            },
            move |result| {
                let seconds = started.elapsed().as_secs_f64();
                outbox.push(
                    true,
                    Box::new(move |owner: &mut S| {
                        let result = match result {
                            Ok(_) if cancelled.is_cancelled() => Err(AppError::Cancelled),
                            other => other,
                        };
                        let finished = Finished {
                            name: job_name,
                            seconds,
                            result,
                        };
                        done(owner, finished);
                    }),
                );
            },
        );
        Ticket {
            name,
            progress,
            started,
            entry: Some(Entry {
                id,
                entries: self.entries.clone(),
            }),
        }
    }

    /// Applies to `owner`, in the order they were queued, the deliveries of jobs started for
    /// it; returns how many. A job leaves the list as its last delivery is applied, so that what
    /// it does may start the next job of its kind.
    pub fn deliver_to<S: 'static>(&self, owner: &mut S) -> usize {
        let mut applied = 0;
        loop {
            // One at a time: applying a delivery may abandon a job whose delivery is queued.
            let next = self.entries.lock().ok().and_then(|mut e| {
                let d = e.queued.pop_front()?;
                if d.last {
                    e.live.retain(|(id, _)| *id != d.id);
                }
                Some(d)
            });
            let Some(delivery) = next else {
                return applied;
            };
            match delivery.apply.downcast::<Apply<S>>() {
                Ok(apply) => (*apply)(owner),
                Err(_) => debug_assert!(false, "a job's delivery for another owner type"),
            }
            applied += 1;
        }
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

    /// A part of a made-up owner with one job kind: how a new kind plugs into the registry.
    #[derive(Default)]
    struct Counter {
        total: usize,
        streamed: Vec<usize>,
        errors: Vec<String>,
        job: Option<Ticket>,
    }

    impl Counter {
        fn start(&mut self, registry: &JobRegistry, n: usize) {
            self.job = Some(registry.spawn_streaming(
                JobKind::File,
                "count",
                move |_, outbox: &Outbox<Counter>| {
                    for i in 0..n {
                        outbox.send(move |c: &mut Counter| c.streamed.push(i));
                    }
                    Ok(n)
                },
                |c: &mut Counter, done| {
                    c.job = None;
                    match done.result {
                        Ok(n) => c.total += n,
                        Err(e) => c.errors.push(e.to_string()),
                    }
                },
            ));
        }
    }

    fn wait_until_delivered(registry: &JobRegistry, counter: &mut Counter) {
        let started = std::time::Instant::now();
        while counter.job.is_some() && started.elapsed().as_secs() < 30 {
            registry.deliver_to(counter);
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    }

    #[test]
    fn a_new_job_kind_delivers_through_the_registry_in_order() {
        let registry = JobRegistry::default();
        let mut counter = Counter::default();
        counter.start(&registry, 3);
        assert!(registry.running(JobKind::File));
        wait_until_delivered(&registry, &mut counter);
        assert_eq!(counter.streamed, vec![0, 1, 2]);
        assert_eq!(counter.total, 3);
        assert!(counter.errors.is_empty());
        assert!(!registry.any_running());
        // Nothing is delivered twice.
        assert_eq!(registry.deliver_to(&mut counter), 0);
    }

    #[test]
    fn an_abandoned_job_delivers_nothing() {
        let registry = JobRegistry::default();
        let mut counter = Counter::default();
        counter.start(&registry, 5);
        let ticket = counter.job.take().expect("started");
        while !ticket.is_finished() {
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        drop(ticket);
        assert_eq!(registry.deliver_to(&mut counter), 0);
        assert_eq!((counter.total, counter.streamed.len()), (0, 0));
        assert!(!registry.any_running());
    }

    #[test]
    fn a_job_is_listed_until_delivered_and_cancel_ends_it() {
        let registry = JobRegistry::default();
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let mut result: Option<Result<(), AppError>> = None;
        let _slow = registry.spawn_for(
            JobKind::Model,
            "slow",
            move |p| {
                // Runs until cancelled (or the test drops the sender).
                while !crate::progress::Progress::is_cancelled(p) {
                    if rx.try_recv().is_ok() {
                        break;
                    }
                    std::thread::sleep(std::time::Duration::from_millis(1));
                }
                Ok(())
            },
            |r: &mut Option<Result<(), AppError>>, done| *r = Some(done.result),
        );
        assert!(registry.running(JobKind::Model));
        assert!(!registry.running(JobKind::Walk));
        assert_eq!(registry.list().len(), 1);
        assert!(registry.status_line().unwrap().starts_with("slow"));
        registry.cancel_all();
        while result.is_none() {
            registry.deliver_to(&mut result);
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        // The work returned Ok after noticing the cancel: delivered as an error.
        assert!(
            matches!(result, Some(Err(AppError::Cancelled))),
            "{result:?}"
        );
        assert!(!registry.any_running());
        assert!(registry.status_line().is_none());
        drop(tx);
    }
}
