//! [`SfpcaStudy`]: a plan of the eq. 7 weight fit (which start points, a screening of them,
//! and how far the survivors go on), the research knobs behind [`SfpcaStart`]. A study is
//! checked before it runs ([`SfpcaStudy::check`], after linfa's `ParamGuard`): combinations
//! that do nothing are refused with the reason.

use super::params::{SfpcaParams, SfpcaStart};

/// The variables in which L-BFGS-B minimizes eq. 7.
///
/// Eq. 7's objective does not change when every weight is scaled by one factor, and a weight's
/// effect on it is relative (doubling a weight of 0.01 matters as much as doubling one of 10),
/// so steps in ln w do not depend on the start point's units (all-ones against one over each
/// feature's standard deviation) where steps in w do.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum WeightSteps {
    /// The weights themselves, each at least [`SfpcaParams::lower_bound`] (the paper's code).
    #[default]
    Linear,
    /// θ = ln w, the gradient `g_w ⊙ w`; each run keeps every weight within a factor
    /// [`LOG_STEP_BOX`] of the run's start point (and at least [`SfpcaParams::lower_bound`]).
    Log,
}

/// How far (a factor either way) one run in [`WeightSteps::Log`] may move a weight from its
/// start point. Without a box a line search's trial step can raise one weight by orders of
/// magnitude in one step, and the weighted clips then fall below the numerical rank.
pub const LOG_STEP_BOX: f64 = 100.0;

/// The clips of each subset of the continuation ([`SfpcaStudy::continuation`]), and the size
/// up to which [`SfpcaStart::Default`] runs [`SfpcaStudy::small_fit`] instead: at or below it
/// a subset would be every clip, and there is no cheaper stage.
pub const CONTINUATION_CLIPS: usize = 250;

/// The continuation's [`Screening::keep_within`]: where the two starts' subset end points are
/// within 5 % of each other on the fit's clips, both go on there. Which of two close ends lies
/// in the better basin is as much luck as which is lower at the handoff (docs/results.md,
/// "SFPCA start"); 5 % is the smallest of 2, 5, 10 and 20 % that includes the one paper-scale
/// fit the one-end handoff missed (its ends 2.4 % apart).
pub const CONTINUATION_BOTH_ENDS_WITHIN: f64 = 0.05;

/// Which clips a screening's runs use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ScreeningSubsets {
    /// One subset (seed 0) for every start.
    #[default]
    Shared,
    /// Start j on its own subset (seed j): a basin of one subset's objective that is poor on
    /// the fit's clips then catches one start only.
    PerStart,
    /// Every start on two subsets (seeds 0 and 1).
    Two,
}

/// The first stage of a [`SfpcaStudy`]: every start runs `iterations` L-BFGS-B iterations on
/// its subset, the end points are compared on the fit's clips, and the `keep` lowest (and any
/// other within `keep_within` of the lowest) go on.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Screening {
    /// Clips of each subset, a seeded sample of the fit's clips (at least dims + 2); `None`:
    /// the fit's clips themselves.
    pub clips: Option<usize>,
    pub subsets: ScreeningSubsets,
    pub iterations: usize,
    /// How many of the lowest end points go on.
    pub keep: usize,
    /// Other end points go on too where their objective is within this fraction of the
    /// lowest's (`f ≤ (1 + δ) f_lowest`).
    pub keep_within: Option<f64>,
}

impl Screening {
    /// [`SfpcaStudy::small_fit`]'s: 10 iterations of every start on the fit's own clips, the
    /// 2 lowest end points go on.
    pub fn small_fit() -> Screening {
        Screening {
            clips: None,
            subsets: ScreeningSubsets::Shared,
            iterations: 10,
            keep: 2,
            keep_within: None,
        }
    }
}

/// A plan of the eq. 7 weight fit. Start points: the better of all-ones and normalization on
/// the fit's clips, the other with `both_starts`, `segment_starts` points between them on the
/// geometric segment (`w = w_better^(1−t) · w_other^t`, t = i / (n + 1)), and `random_starts`
/// seeded log-normal perturbations of the better one (σ = 0.5 in log weight). Without a
/// screening every start runs to convergence and the lowest optimum is kept; with one, the
/// survivors go on for `full_iterations` on the fit's clips.
///
/// ```
/// use motion_atlas::reduce::{SfpcaStart, SfpcaStudy};
/// let oracle = SfpcaStudy::for_start(SfpcaStart::Oracle, 100);
/// assert_eq!((oracle.starts(), oracle.screening), (6, None));
/// // A screening that keeps every start is the multi-start fit itself:
/// let mut wasteful = SfpcaStudy::small_fit();
/// wasteful.screening.as_mut().unwrap().keep = wasteful.starts();
/// assert!(wasteful.check().is_err());
/// ```
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SfpcaStudy {
    pub both_starts: bool,
    pub segment_starts: usize,
    pub random_starts: usize,
    /// The random starts' seed.
    pub seed: u64,
    pub screening: Option<Screening>,
    /// Iterations of each run on the fit's clips after the screening (`None`:
    /// [`SfpcaParams::max_iterations`]; `Some(0)`: none, the screening's lowest end is kept).
    pub full_iterations: Option<usize>,
    /// The variables of every run.
    pub steps: WeightSteps,
}

/// Why a [`SfpcaStudy`] is refused: each does nothing, or nothing more than a simpler study.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StudyError {
    #[error("the screening runs 0 iterations: it would rank the starts by where they begin")]
    NoScreeningIterations,
    #[error("the screening keeps no end point: keep must be at least 1")]
    KeepsNothing,
    #[error(
        "the screening keeps {keep} of {runs} end points on the fit's own clips: every start goes on, which is the multi-start fit without a screening"
    )]
    KeepsEveryEnd { keep: usize, runs: usize },
    #[error("keep-within {0} is not a fraction of at least 0")]
    BadFraction(f64),
    #[error("keep-within does nothing when the screening keeps every one of its {runs} end points")]
    WithinWithoutChoice { runs: usize },
    #[error(
        "{0:?} subsets differ only on fewer clips than the fit's: give the screening's clips, or use shared subsets"
    )]
    SubsetsWithoutClips(ScreeningSubsets),
    #[error(
        "a screening of one start on the fit's own clips only cuts one run in two: add starts or give the screening fewer clips"
    )]
    OneStartScreened,
    #[error(
        "the screening runs {iterations} iterations on the fit's own clips, at least the full budget of {full}: it is the multi-start fit itself"
    )]
    ScreeningToConvergence { iterations: usize, full: usize },
    #[error(
        "with no iterations after the screening only its lowest end counts: keep 1 and no keep-within"
    )]
    KeptEndsNotRun,
    #[error("no screening and no iterations: the weights would be a start point")]
    NoRun,
}

/// A [`SfpcaStudy`] that passed [`SfpcaStudy::check`].
#[derive(Clone, Debug, PartialEq)]
pub struct CheckedStudy(SfpcaStudy);

impl CheckedStudy {
    pub fn study(&self) -> &SfpcaStudy {
        &self.0
    }
}

impl std::ops::Deref for CheckedStudy {
    type Target = SfpcaStudy;
    fn deref(&self) -> &SfpcaStudy {
        &self.0
    }
}

impl SfpcaStudy {
    /// One run to convergence from the better of all-ones and normalization (the paper's
    /// code; [`SfpcaStart::Single`]).
    pub fn single() -> SfpcaStudy {
        SfpcaStudy {
            both_starts: false,
            segment_starts: 0,
            random_starts: 0,
            seed: 0,
            screening: None,
            full_iterations: None,
            steps: WeightSteps::Linear,
        }
    }

    /// Full runs from all-ones and normalization ([`SfpcaStart::Both`]).
    pub fn both() -> SfpcaStudy {
        SfpcaStudy {
            both_starts: true,
            ..SfpcaStudy::single()
        }
    }

    /// Full runs from both starts and 4 random ones (seed 0), the reference of
    /// `bench sfpca-robustness` ([`SfpcaStart::Oracle`]).
    pub fn oracle() -> SfpcaStudy {
        SfpcaStudy {
            random_starts: 4,
            ..SfpcaStudy::both()
        }
    }

    /// The continuation from fewer clips, the default above [`CONTINUATION_CLIPS`] clips:
    /// all-ones and normalization each run to convergence on its own seeded 250-clip subset
    /// of the fit's clips (about a seventh of the cost per evaluation at 1,000 clips), then at
    /// most 30 iterations on the fit's clips from the end point lower there (from both, the
    /// lower optimum kept, where they are within [`CONTINUATION_BOTH_ENDS_WITHIN`] of each
    /// other), every run in log steps.
    pub fn continuation() -> SfpcaStudy {
        SfpcaStudy {
            both_starts: true,
            screening: Some(Screening {
                clips: Some(CONTINUATION_CLIPS),
                subsets: ScreeningSubsets::PerStart,
                iterations: 200,
                keep: 1,
                keep_within: Some(CONTINUATION_BOTH_ENDS_WITHIN),
            }),
            full_iterations: Some(30),
            steps: WeightSteps::Log,
            ..SfpcaStudy::single()
        }
    }

    /// The default up to [`CONTINUATION_CLIPS`] clips: both starts, 2 points between them
    /// and 2 random ones (seed 1, not the oracle's) run 10 iterations each on the fit's
    /// clips; the 2 lowest go on to convergence and the lower optimum is kept; every run in
    /// log steps. About twice the single start's time; chosen from five plans by a rule
    /// written before the run (docs/results.md, "SFPCA start").
    pub fn small_fit() -> SfpcaStudy {
        SfpcaStudy {
            both_starts: true,
            segment_starts: 2,
            random_starts: 2,
            seed: 1,
            screening: Some(Screening::small_fit()),
            full_iterations: None,
            steps: WeightSteps::Log,
        }
    }

    /// The plan of `start` for a weight fit on `clips` clips.
    pub fn for_start(start: SfpcaStart, clips: usize) -> SfpcaStudy {
        match start {
            SfpcaStart::Default if clips > CONTINUATION_CLIPS => SfpcaStudy::continuation(),
            SfpcaStart::Default => SfpcaStudy::small_fit(),
            SfpcaStart::Single => SfpcaStudy::single(),
            SfpcaStart::Both => SfpcaStudy::both(),
            SfpcaStart::Oracle => SfpcaStudy::oracle(),
        }
    }

    /// The number of start points.
    pub fn starts(&self) -> usize {
        1 + usize::from(self.both_starts) + self.segment_starts + self.random_starts
    }

    /// The screening's runs: one per start and subset.
    pub fn screening_runs(&self) -> usize {
        let per_start = match self.screening.as_ref().map(|s| s.subsets) {
            Some(ScreeningSubsets::Two) => 2,
            _ => 1,
        };
        self.starts() * per_start
    }

    /// Refuses a study with a part that does nothing ([`StudyError`]). The full budget a
    /// screening is compared with is [`SfpcaParams::max_iterations`]'s default where
    /// `full_iterations` is `None`.
    pub fn check(self) -> Result<CheckedStudy, StudyError> {
        let full = self
            .full_iterations
            .unwrap_or(SfpcaParams::default().max_iterations);
        let Some(s) = &self.screening else {
            return if full == 0 {
                Err(StudyError::NoRun)
            } else {
                Ok(CheckedStudy(self))
            };
        };
        let runs = self.screening_runs();
        if s.iterations == 0 {
            return Err(StudyError::NoScreeningIterations);
        }
        if s.keep == 0 {
            return Err(StudyError::KeepsNothing);
        }
        if let Some(delta) = s.keep_within {
            if !(delta.is_finite() && delta >= 0.0) {
                return Err(StudyError::BadFraction(delta));
            }
            if s.keep >= runs {
                return Err(StudyError::WithinWithoutChoice { runs });
            }
        }
        if full == 0 && (s.keep > 1 || s.keep_within.is_some()) {
            return Err(StudyError::KeptEndsNotRun);
        }
        if s.clips.is_none() {
            if s.subsets != ScreeningSubsets::Shared {
                return Err(StudyError::SubsetsWithoutClips(s.subsets));
            }
            if self.starts() == 1 {
                return Err(StudyError::OneStartScreened);
            }
            if s.keep >= runs {
                return Err(StudyError::KeepsEveryEnd { keep: s.keep, runs });
            }
            if s.iterations >= full {
                return Err(StudyError::ScreeningToConvergence {
                    iterations: s.iterations,
                    full,
                });
            }
        }
        Ok(CheckedStudy(self))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A screening of `keep` on the fit's own clips of the small fit's starts.
    fn screened(adjust: impl FnOnce(&mut SfpcaStudy, &mut Screening)) -> SfpcaStudy {
        let mut study = SfpcaStudy::small_fit();
        let mut screening = study.screening.take().unwrap();
        adjust(&mut study, &mut screening);
        study.screening = Some(screening);
        study
    }

    #[test]
    fn every_plan_of_a_start_passes_its_check() {
        for start in SfpcaStart::ALL {
            for clips in [20, CONTINUATION_CLIPS, CONTINUATION_CLIPS + 1, 5000] {
                let study = SfpcaStudy::for_start(start, clips);
                assert!(
                    study.clone().check().is_ok(),
                    "{start:?} at {clips}: {study:?}"
                );
            }
        }
        assert_eq!(
            SfpcaStudy::for_start(SfpcaStart::Default, CONTINUATION_CLIPS),
            SfpcaStudy::small_fit()
        );
        assert_eq!(
            SfpcaStudy::for_start(SfpcaStart::Default, CONTINUATION_CLIPS + 1),
            SfpcaStudy::continuation()
        );
        assert_eq!(SfpcaStudy::oracle().starts(), 6);
        assert_eq!(SfpcaStudy::small_fit().starts(), 6);
    }

    #[test]
    fn a_screening_of_no_iterations_is_refused() {
        let study = screened(|_, s| s.iterations = 0);
        assert_eq!(study.check(), Err(StudyError::NoScreeningIterations));
    }

    #[test]
    fn a_screening_that_keeps_nothing_is_refused() {
        let study = screened(|_, s| s.keep = 0);
        assert_eq!(study.check(), Err(StudyError::KeepsNothing));
    }

    #[test]
    fn a_screening_on_the_fit_clips_that_keeps_every_end_is_refused() {
        let study = screened(|_, s| s.keep = 6);
        assert_eq!(
            study.check(),
            Err(StudyError::KeepsEveryEnd { keep: 6, runs: 6 })
        );
        // On fewer clips, keeping every end is a continuation of every start: allowed.
        let on_fewer = screened(|_, s| {
            s.keep = 6;
            s.clips = Some(50);
        });
        assert!(on_fewer.check().is_ok());
    }

    #[test]
    fn a_keep_within_that_is_no_fraction_or_has_no_choice_is_refused() {
        let bad = screened(|_, s| s.keep_within = Some(-0.1));
        assert_eq!(bad.check(), Err(StudyError::BadFraction(-0.1)));
        let nan = screened(|_, s| s.keep_within = Some(f64::NAN));
        assert!(matches!(nan.check(), Err(StudyError::BadFraction(_))));
        let no_choice = screened(|_, s| {
            s.clips = Some(50);
            s.keep = 6;
            s.keep_within = Some(0.05);
        });
        assert_eq!(
            no_choice.check(),
            Err(StudyError::WithinWithoutChoice { runs: 6 })
        );
    }

    #[test]
    fn subsets_on_the_fit_clips_are_refused() {
        for subsets in [ScreeningSubsets::PerStart, ScreeningSubsets::Two] {
            let study = screened(|_, s| s.subsets = subsets);
            assert_eq!(study.check(), Err(StudyError::SubsetsWithoutClips(subsets)));
        }
    }

    #[test]
    fn one_start_screened_on_the_fit_clips_is_refused() {
        let study = screened(|study, s| {
            study.both_starts = false;
            study.segment_starts = 0;
            study.random_starts = 0;
            s.keep = 1;
        });
        assert_eq!(study.check(), Err(StudyError::OneStartScreened));
    }

    #[test]
    fn a_screening_to_convergence_on_the_fit_clips_is_refused() {
        let study = screened(|_, s| s.iterations = 200);
        assert_eq!(
            study.check(),
            Err(StudyError::ScreeningToConvergence {
                iterations: 200,
                full: 200
            })
        );
    }

    #[test]
    fn kept_ends_that_never_run_are_refused() {
        let study = screened(|study, _| study.full_iterations = Some(0));
        assert_eq!(study.check(), Err(StudyError::KeptEndsNotRun));
        let within = SfpcaStudy {
            full_iterations: Some(0),
            ..SfpcaStudy::continuation()
        };
        assert_eq!(within.check(), Err(StudyError::KeptEndsNotRun));
    }

    #[test]
    fn no_screening_and_no_run_is_refused() {
        let study = SfpcaStudy {
            full_iterations: Some(0),
            ..SfpcaStudy::oracle()
        };
        assert_eq!(study.check(), Err(StudyError::NoRun));
    }

    /// Each refusal's message says why.
    #[test]
    fn refusals_say_why() {
        let e = screened(|_, s| s.keep = 6).check().unwrap_err().to_string();
        assert!(e.contains("every start goes on"), "{e}");
        let e = screened(|_, s| s.subsets = ScreeningSubsets::Two)
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.contains("fewer clips"), "{e}");
    }
}
