//! The SFPCA start flags of `build`, `evaluate`, `evaluate-npz` and `latent`.

use crate::reduce::{ScreeningSubsets, SfpcaParams, SfpcaScreening, WeightSteps};

/// How the SFPCA weight fit starts (`build`, `evaluate`, `evaluate-npz`, `latent`). Without a
/// flag: [`SfpcaScreening::continuation`], the default of [`SfpcaParams`].
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct SfpcaStartArgs {
    /// SFPCA: full runs from both start points (all-ones and normalization) on the fit's clips,
    /// the lower eq. 7 optimum kept (about twice the single start's time; with
    /// `--sfpca-screen`, the screened run and a full run from the other start).
    #[arg(long)]
    pub sfpca_both_starts: bool,
    /// SFPCA: screen 6 start points (all-ones, normalization, 4 seeded perturbations) for 25
    /// iterations on 250 clips, then fit fully from the best end point.
    #[arg(long)]
    pub sfpca_screen: bool,
    /// SFPCA: the continuation from fewer clips (the default, said explicitly): each start
    /// point runs to convergence on its own seeded 250-clip subset, then at most 30 iterations
    /// on the fit's clips from the end point that is lower on them (from both, the lower
    /// optimum kept, where they are within 5 % of each other there), in log steps (see
    /// `--sfpca-steps`, `--sfpca-subsets` and `--sfpca-both-ends-within`).
    #[arg(long, conflicts_with_all = ["sfpca_screen", "sfpca_both_starts", "sfpca_single_start"])]
    pub sfpca_continue: bool,
    /// SFPCA: one run on the fit's clips from the better of all-ones and normalization (the
    /// default until 2026-12-22; often stops in a poorer basin).
    #[arg(long, conflicts_with_all = ["sfpca_screen", "sfpca_both_starts"])]
    pub sfpca_single_start: bool,
    /// SFPCA: the variables the screened fit's L-BFGS-B runs step in (the continuation's or
    /// `--sfpca-screen`'s): the weights (`linear`) or their logarithms (`log`, each run keeping
    /// every weight within a factor 100 of its start). Default: `log` for the continuation,
    /// `linear` for `--sfpca-screen`; unscreened runs always step in the weights.
    #[arg(long, value_enum, conflicts_with_all = ["sfpca_single_start", "sfpca_both_starts"])]
    pub sfpca_steps: Option<StepsArg>,
    /// SFPCA: the subsets of the screened fit's runs on fewer clips (the continuation's or
    /// `--sfpca-screen`'s): one `shared` by every start (the lower end on it handed on),
    /// one per start (`per-start`), or `two` for every start (the end lowest on the fit's
    /// clips handed on). Default: `per-start` for the continuation, `shared` for
    /// `--sfpca-screen`.
    #[arg(long, value_enum, conflicts_with_all = ["sfpca_single_start", "sfpca_both_starts"])]
    pub sfpca_subsets: Option<SubsetsArg>,
    /// SFPCA: with subsets per start or two, both subset end points go on to the fit's clips
    /// when the runner-up's objective there is within FRACTION of the lowest's (the lower
    /// optimum kept); 0: only the lowest goes on (the continuation of 2026-12-23). Default:
    /// 0.05 for the continuation, 0 for `--sfpca-screen`.
    #[arg(long, value_name = "FRACTION", value_parser = parse_fraction,
          conflicts_with_all = ["sfpca_single_start", "sfpca_both_starts"])]
    pub sfpca_both_ends_within: Option<f64>,
}

/// A finite fraction of at least 0 (`--sfpca-both-ends-within`, `--screen-both-ends-within`).
pub(super) fn parse_fraction(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!(
            "`{s}`: expected a fraction of at least 0, e.g. 0.05"
        )),
    }
}

/// [`SfpcaScreening::both_ends_within`] of a fraction from the command line (0: `None`).
pub(super) fn both_ends_within(fraction: f64) -> Option<f64> {
    (fraction > 0.0).then_some(fraction)
}

/// `--sfpca-steps` and `bench sfpca-robustness --screen-steps`: [`WeightSteps`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum StepsArg {
    Linear,
    Log,
}

impl From<StepsArg> for WeightSteps {
    fn from(arg: StepsArg) -> WeightSteps {
        match arg {
            StepsArg::Linear => WeightSteps::Linear,
            StepsArg::Log => WeightSteps::Log,
        }
    }
}

/// `--sfpca-subsets` and `bench sfpca-robustness --screen-subsets`: [`ScreeningSubsets`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SubsetsArg {
    Shared,
    PerStart,
    Two,
}

impl From<SubsetsArg> for ScreeningSubsets {
    fn from(arg: SubsetsArg) -> ScreeningSubsets {
        match arg {
            SubsetsArg::Shared => ScreeningSubsets::Shared,
            SubsetsArg::PerStart => ScreeningSubsets::PerStart,
            SubsetsArg::Two => ScreeningSubsets::Two,
        }
    }
}

impl SfpcaStartArgs {
    /// Sets `s.both_starts` and `s.screening` (with its steps and subsets) from the flags.
    pub fn apply(&self, s: &mut SfpcaParams) {
        self.apply_starts(s);
        if let Some(screening) = s.screening.as_mut() {
            if let Some(steps) = self.sfpca_steps {
                screening.steps = steps.into();
            }
            if let Some(subsets) = self.sfpca_subsets {
                screening.subsets = subsets.into();
            }
            if let Some(fraction) = self.sfpca_both_ends_within {
                screening.both_ends_within = both_ends_within(fraction);
            }
        }
    }

    /// What the flags choose, in words, for a bench's header: e.g. `the continuation (the
    /// default)` or `one run from the better start`.
    pub fn label(&self) -> String {
        let mut s = SfpcaParams::default();
        self.apply(&mut s);
        match (&s.screening, s.both_starts) {
            (None, false) => "one run from the better start".into(),
            (None, true) => "full runs from both starts".into(),
            (Some(screening), false) if *screening == SfpcaScreening::continuation() => {
                "the continuation (the default)".into()
            }
            (Some(screening), both) => format!(
                "screened ({:?} subsets, {:?} steps{}{})",
                screening.subsets,
                screening.steps,
                // One subset has one end: the gate does not apply there.
                match (screening.subsets, screening.both_ends_within) {
                    (ScreeningSubsets::Shared, _) => String::new(),
                    (_, Some(fraction)) => format!(", both ends on within {fraction}"),
                    (_, None) => ", the lowest end on".into(),
                },
                if both {
                    ", and a full run from the other start"
                } else {
                    ""
                }
            ),
        }
    }

    fn apply_starts(&self, s: &mut SfpcaParams) {
        let given = s.clone();
        *s = if self.sfpca_screen {
            SfpcaParams {
                screening: Some(SfpcaScreening::default()),
                both_starts: self.sfpca_both_starts,
                ..given
            }
        } else if self.sfpca_both_starts {
            given.with_both_starts()
        } else if self.sfpca_single_start {
            given.with_single_start()
        } else {
            SfpcaParams {
                screening: Some(SfpcaScreening::continuation()),
                both_starts: false,
                ..given
            }
        };
    }
}
