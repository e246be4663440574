//! Options shared by the commands that fit several reductions (`evaluate`, `evaluate-npz`).

use crate::reduce::gplvm::GplvmInit;
use crate::reduce::{Method, MethodParams, SfpcaSelection};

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
    pub sfpca_start: super::sfpca_start::SfpcaStartArgs,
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
