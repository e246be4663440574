//! How what the explorer plays moves: the motion-quality report (`analysis::quality`) of a
//! walk or scene, against the takes its primitives were cut from, and of a whole source take,
//! on its own. Both are measured in the background jobs that make them (the UI only shows the
//! figures); their pops become marks on the playback timeline.

use std::collections::BTreeSet;
use std::path::Path;
use std::sync::Arc;

use crate::analysis::{CaptureFigures, MotionQuality, QualityParams, TakeMotion, capture_figures};
use crate::app::AppError;
use crate::database::{DatabaseConfig, PreparedDatabase, load_source_take};
use crate::motion::Take;

/// The captures' pooled figures and their centimetres per file unit.
pub type Captures = Arc<(CaptureFigures, f64)>;

/// Capture figures with what they were measured from: the database and its primitives (a
/// walk on other primitives, or on a reloaded database, measures its own).
#[derive(Clone, Debug)]
pub struct CapturedFrom {
    pub db: Arc<PreparedDatabase>,
    pub primitives: Vec<usize>,
    pub figures: Captures,
}

impl CapturedFrom {
    /// Whether these figures are those of `primitives` of `db`.
    pub fn is_of(&self, db: &Arc<PreparedDatabase>, primitives: &[usize]) -> bool {
        Arc::ptr_eq(&self.db, db) && self.primitives == primitives
    }
}

/// A report of what is shown, and what it was measured against.
#[derive(Clone, Debug)]
pub struct ShownQuality {
    pub report: MotionQuality,
    /// The report's pops as timeline marks (made once, drawn every frame).
    pub marks: Vec<TimelineMark>,
    /// How many capture takes the ratios and the pop threshold come from (0: none, the default
    /// threshold).
    pub captures: usize,
}

impl ShownQuality {
    /// Measures `take` (named `name` in the report), against `captures` when given.
    pub fn measure(take: &Take, name: &str, captures: Option<&Captures>) -> Option<ShownQuality> {
        let motion = TakeMotion::measure(take);
        let against = captures.map(|c| (&c.0, c.1));
        let report = motion
            .quality(name, &QualityParams::default(), against)
            .ok()?;
        Some(ShownQuality {
            marks: pop_marks(&report),
            report,
            captures: captures.map_or(0, |c| c.0.files),
        })
    }

    /// One line for a panel: the acceleration p99 (against the captures' where measured) and
    /// the pops.
    pub fn line(&self) -> String {
        let r = &self.report;
        let pops = match self.marks.len() {
            0 => "no pops".to_string(),
            1 => "1 pop (marked on the timeline)".to_string(),
            n => format!("{n} pops (marked on the timeline)"),
        };
        match &r.ratios {
            Some(q) => format!(
                "motion: acceleration p99 {:.2}× and max {:.2}× the {} captures', {pops}",
                q.acceleration_p99, q.acceleration_max, self.captures
            ),
            None => format!(
                "motion: acceleration p99 {:.0} {u}/s², max {:.0} at frame {} ({}), {pops}",
                r.acceleration.p99,
                r.acceleration.max,
                r.acceleration.max_frame,
                r.acceleration.max_joint,
                u = r.units
            ),
        }
    }
}

/// A mark on the playback timeline: a pop, at the frame of its largest acceleration.
#[derive(Clone, Debug, PartialEq)]
pub struct TimelineMark {
    pub frame: usize,
    /// What the mark's hover text says.
    pub label: String,
}

/// The pops of a report as timeline marks: a run of consecutive pop frames is one mark, at
/// its largest (one jump shows on the frames either side of it too).
pub fn pop_marks(report: &MotionQuality) -> Vec<TimelineMark> {
    let mut marks: Vec<TimelineMark> = Vec::new();
    let mut run_end = None;
    let mut best = f64::NEG_INFINITY;
    for pop in &report.pops {
        let continues = run_end == Some(pop.frame.wrapping_sub(1));
        if !continues {
            best = f64::NEG_INFINITY;
        }
        if pop.value > best {
            best = pop.value;
            let mark = TimelineMark {
                frame: pop.frame,
                label: format!(
                    "pop at frame {}: {} at {:.0} {}/s² (above {:.0})",
                    pop.frame, pop.joint, pop.value, report.units, report.pop_threshold
                ),
            };
            match marks.last_mut() {
                Some(last) if continues => *last = mark,
                _ => marks.push(mark),
            }
        }
        run_end = Some(pop.frame);
    }
    marks
}

/// The pooled figures of the source takes the `primitives` were cut from (each loaded as the
/// database loads it). Errors name the take that could not be read.
pub fn captures_of(
    config: &DatabaseConfig,
    db: &PreparedDatabase,
    primitives: &[usize],
) -> Result<Captures, AppError> {
    let mut seen = BTreeSet::new();
    let mut takes = Vec::new();
    for &i in primitives {
        let Some(p) = db.primitives.get(i) else {
            continue;
        };
        for clip in &p.clips {
            if !seen.insert(clip.source.clone()) {
                continue;
            }
            let take = load_source_take(config, &p.name, Path::new(&clip.source), &p.skeleton)
                .map_err(|e| AppError::from(e).within(clip.source.clone()))?;
            takes.push((clip.source.clone(), TakeMotion::measure(&take)));
        }
    }
    let (figures, cm) = capture_figures(&takes, &QualityParams::default())?;
    Ok(Arc::new((figures, cm)))
}

impl super::AppState {
    /// The quality of what the playback bar plays: the shown walk's, else the whole take's.
    pub fn shown_quality(&self) -> Option<&Arc<ShownQuality>> {
        if self.walk().shown().is_some() {
            return self.walk().quality();
        }
        self.data().take().and_then(|t| t.quality.as_ref())
    }

    /// The pops of what is played, as marks on the playback timeline.
    pub fn timeline_marks(&self) -> &[TimelineMark] {
        self.shown_quality().map_or(&[], |q| &q.marks)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::Pop;

    fn pop(frame: usize, value: f64) -> Pop {
        Pop {
            frame,
            joint: "Hips".into(),
            value,
        }
    }

    #[test]
    fn captures_are_reused_only_for_the_same_database_and_primitives() {
        let take = crate::demo::walk_take(&crate::demo::demo_takes().0[0]);
        let motion = vec![("walk".to_string(), TakeMotion::measure(&take))];
        let figures = Arc::new(capture_figures(&motion, &QualityParams::default()).unwrap());
        let db = || {
            Arc::new(PreparedDatabase {
                name: "demo".into(),
                primitives: Vec::new(),
            })
        };
        let (a, b) = (db(), db());
        let from = CapturedFrom {
            db: a.clone(),
            primitives: vec![0, 1],
            figures,
        };
        assert!(from.is_of(&a, &[0, 1]));
        assert!(!from.is_of(&a, &[0, 2]));
        // A reloaded database of the same name and content is another database.
        assert!(!from.is_of(&b, &[0, 1]));
    }

    #[test]
    fn a_run_of_pop_frames_is_one_mark_at_its_largest() {
        let take = crate::demo::walk_take(&crate::demo::demo_takes().0[0]);
        let mut report = TakeMotion::measure(&take)
            .quality("walk", &QualityParams::default(), None)
            .unwrap();
        report.pops = vec![pop(9, 2.0), pop(10, 5.0), pop(11, 3.0), pop(30, 1.0)];
        let marks = pop_marks(&report);
        let frames: Vec<usize> = marks.iter().map(|m| m.frame).collect();
        assert_eq!(frames, vec![10, 30]);
        assert!(marks[0].label.starts_with("pop at frame 10: Hips"));
    }
}
