//! The SFPCA start flags of `build`, `evaluate`, `evaluate-npz` and `latent`.

use crate::reduce::{SfpcaParams, SfpcaScreening};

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
    /// SFPCA: the continuation from fewer clips (the default, said explicitly): both start
    /// points run to convergence on 250 clips, then at most 30 iterations on the fit's clips
    /// from the lower end point.
    #[arg(long, conflicts_with_all = ["sfpca_screen", "sfpca_both_starts", "sfpca_single_start"])]
    pub sfpca_continue: bool,
    /// SFPCA: one run on the fit's clips from the better of all-ones and normalization (the
    /// default until 2026-12-22; often stops in a poorer basin).
    #[arg(long, conflicts_with_all = ["sfpca_screen", "sfpca_both_starts"])]
    pub sfpca_single_start: bool,
}

impl SfpcaStartArgs {
    /// Sets `s.both_starts` and `s.screening` from the flags.
    pub fn apply(&self, s: &mut SfpcaParams) {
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
