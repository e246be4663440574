//! `--sfpca-start` of every command that fits SFPCA (`build`, `evaluate`, `evaluate-npz`,
//! `latent`, `bench paper-scale`), and the error for the start flags it replaced.

use crate::reduce::{SfpcaParams, SfpcaStart};

/// Where the SFPCA weight fit starts.
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct SfpcaStartArgs {
    /// SFPCA: where the weight fit starts. `default`: several starts screened on the fit's
    /// clips and the best two run to convergence (up to 250 clips), the continuation from
    /// 250-clip subsets above that (about 2× the single start's time); `single`: one run from
    /// the better of all-ones and normalization (the paper's code, the cheapest); `both`: full
    /// runs from both (about 2×); `oracle`: full runs from both and 4 random starts (about 6×).
    #[arg(long, value_name = "START", default_value = "default", value_parser = parse_start)]
    pub sfpca_start: SfpcaStart,
}

fn parse_start(s: &str) -> anyhow::Result<SfpcaStart> {
    SfpcaStart::from_name(s)
        .ok_or_else(|| anyhow::anyhow!("unknown SFPCA start `{s}` (default, single, both, oracle)"))
}

impl SfpcaStartArgs {
    /// Sets `s.start`.
    pub fn apply(&self, s: &mut SfpcaParams) {
        s.start = self.sfpca_start;
    }

    /// The start, for a bench's header: e.g. `default`.
    pub fn label(&self) -> &'static str {
        self.sfpca_start.name()
    }
}

/// The start flags `--sfpca-start` replaced, by what follows `--sfpca-`, with the start each
/// meant (`None`: a research setting, now `bench sfpca-robustness`'s `--study-*`).
const REPLACED: [(&str, Option<&str>); 7] = [
    ("both-starts", Some("both")),
    ("single-start", Some("single")),
    ("continue", Some("default")),
    ("screen", None),
    ("steps", None),
    ("subsets", None),
    ("both-ends-within", None),
];

/// The error for a replaced start flag among `args` (`--sfpca-both-starts`, …): what to write
/// instead. `None` where no argument is one.
pub(super) fn replaced_flag(args: &[String]) -> Option<String> {
    args.iter().find_map(|arg| {
        let name = arg.strip_prefix("--sfpca-")?;
        let name = name.split('=').next().unwrap_or(name);
        let (_, start) = REPLACED.iter().find(|(old, _)| *old == name)?;
        Some(match start {
            Some(start) => format!(
                "`{arg}` was replaced by `--sfpca-start {start}` (one of default, single, both, oracle)"
            ),
            None => format!(
                "`{arg}` was replaced by `--sfpca-start default|single|both|oracle`; the research settings of the weight fit are `bench sfpca-robustness --study-*`"
            ),
        })
    })
}
