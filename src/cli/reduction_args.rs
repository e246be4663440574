//! Options shared by the commands that fit several reductions (`evaluate`, `evaluate-npz`).

use crate::reduce::gplvm::GplvmInit;
use crate::reduce::{Method, MethodParams, SfpcaScreening, SfpcaSelection};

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
    /// Fit the SFPCA weights from both start points (all-ones and normalization) and keep the
    /// lower eq. 7 optimum (about twice the fitting time).
    #[arg(long)]
    pub sfpca_both_starts: bool,
    /// SFPCA: screen 6 start points (all-ones, normalization, 4 seeded perturbations) for 25
    /// iterations on 250 clips, then fit fully from the best end point (about 1.7x the time).
    #[arg(long)]
    pub sfpca_screen: bool,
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
                        s.both_starts = self.sfpca_both_starts;
                        s.screening = self.sfpca_screen.then(SfpcaScreening::default);
                    })
                    .with_gplvm(|g| g.init = self.gplvm_init)
            })
            .collect()
    }
}
