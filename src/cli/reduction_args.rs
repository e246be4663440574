//! Options shared by the commands that fit several reductions (`evaluate`, `evaluate-npz`),
//! and the SFPCA start flags they share with `build`.

use crate::reduce::gplvm::GplvmInit;
use crate::reduce::{Method, MethodParams, SfpcaParams, SfpcaScreening, SfpcaSelection};

#[derive(clap::Args, Debug)]
pub struct ReductionArgs {
    /// Methods to fit: fpca, nfpca, sfpca, pca, gplvm (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "fpca,nfpca,sfpca",
          value_parser = super::model::parse_method)]
    pub methods: Vec<Method>,
    /// SFPCA weights: `optimum` (the eq. 7 optimum, the paper's method) or `best` (best-of:
    /// whichever of the optimum, all-ones and normalization weights has the lowest mean joint
    /// distance on the training clips; its rows are named `sfpca-best`).
    #[arg(long, default_value = "optimum", value_parser = super::model::parse_selection)]
    pub sfpca_select: SfpcaSelection,
    #[command(flatten)]
    pub sfpca_start: SfpcaStartArgs,
    /// Where the GPLVM starts: `standardized` (GPy's own start, the default) or `raw` (the raw
    /// FPCA scores and lengthscales 1, the earlier start).
    #[arg(long, default_value = "standardized", value_parser = super::model::parse_gplvm_init)]
    pub gplvm_init: GplvmInit,
    /// Maximum SFPCA iterations per fit (the GPLVM: 1000 evaluations, as the peer).
    #[arg(long, default_value_t = 200)]
    pub max_iterations: usize,
}

impl ReductionArgs {
    /// The methods with their settings, without repeats.
    pub fn method_params(&self) -> Vec<MethodParams> {
        let mut methods: Vec<Method> = Vec::new();
        for m in &self.methods {
            if !methods.contains(m) {
                methods.push(*m);
            }
        }
        methods
            .into_iter()
            .map(|m| {
                MethodParams::new(m)
                    .with_sfpca(|s| {
                        s.selection = self.sfpca_select;
                        s.max_iterations = self.max_iterations;
                        self.sfpca_start.apply(s);
                    })
                    .with_gplvm(|g| g.init = self.gplvm_init)
            })
            .collect()
    }
}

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
        s.both_starts = self.sfpca_both_starts;
        s.screening = if self.sfpca_screen {
            Some(SfpcaScreening::default())
        } else if self.sfpca_both_starts || self.sfpca_single_start {
            None
        } else {
            Some(SfpcaScreening::continuation())
        };
    }
}
