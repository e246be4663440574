//! Reconstruction error against the number of latent dimensions, per method, on training and
//! held-out clips (paper Fig. 3).
//!
//! Each model is fitted on the training clips only (SFPCA weights too) and then measured on
//! both sets, with the definitions of [`reconstruction_errors`].

use std::time::Instant;

use super::{ReconstructionErrors, reconstruction_errors};
use crate::progress::Progress;
use crate::reduce::{FunctionalSet, Method, ReduceError, Reduction, SfpcaParams, SfpcaReport};

/// Which clips a row of errors was measured on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Split {
    Train,
    Test,
}

impl Split {
    /// The name used in CSV files: `train` or `test`.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Test => "test",
        }
    }
}

/// What to evaluate.
#[derive(Clone, Debug)]
pub struct CurveParams {
    pub methods: Vec<Method>,
    /// Numbers of latent dimensions; values above the data's rank are skipped.
    pub dims: Vec<usize>,
    /// Template for the SFPCA fits (its `dims` is replaced per row).
    pub sfpca: SfpcaParams,
}

impl CurveParams {
    /// FPCA, normalized FPCA and SFPCA at `dims`, with default SFPCA settings.
    pub fn new(dims: Vec<usize>) -> CurveParams {
        CurveParams {
            methods: vec![Method::Fpca, Method::Nfpca, Method::Sfpca],
            dims,
            sfpca: SfpcaParams::new(1),
        }
    }
}

/// One fitted model, measured on one split.
#[derive(Clone, Debug)]
pub struct CurveRow {
    pub method: Method,
    pub dims: usize,
    pub split: Split,
    pub errors: ReconstructionErrors,
    /// Seconds to fit the model (the same on both splits' rows).
    pub seconds: f64,
    /// The optimizer's report, for SFPCA rows.
    pub sfpca: Option<SfpcaReport>,
}

/// A seeded random split of `n` clips: `(train, test)` indices, each sorted. The test set has
/// `round(n · test_fraction)` clips (`test_fraction` clamped to 0..0.9).
pub fn train_test_split(n: usize, test_fraction: f64, seed: u64) -> (Vec<usize>, Vec<usize>) {
    use rand::SeedableRng as _;
    use rand::seq::SliceRandom as _;
    let mut idx: Vec<usize> = (0..n).collect();
    idx.shuffle(&mut rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed));
    let test = ((n as f64) * test_fraction.clamp(0.0, 0.9)).round() as usize;
    let (t, r) = idx.split_at(test);
    let (mut train, mut test) = (r.to_vec(), t.to_vec());
    train.sort_unstable();
    test.sort_unstable();
    (train, test)
}

/// The largest number of dimensions worth fitting on `train`: one less than the number of
/// clips (the centred data has at most that rank).
pub fn max_dims(train: &FunctionalSet) -> usize {
    train.len().saturating_sub(1)
}

/// Fits every method at every number of dims on `train` and measures both splits.
///
/// `progress` gets one unit per fitted model (stage `"fit"`) and is polled for
/// cancellation between models and between SFPCA iterations.
pub fn error_curves(
    train: &FunctionalSet,
    test: &FunctionalSet,
    params: &CurveParams,
    progress: &dyn Progress,
) -> Result<Vec<CurveRow>, ReduceError> {
    let limit = max_dims(train);
    let dims: Vec<usize> = params
        .dims
        .iter()
        .copied()
        .filter(|&p| p >= 1 && p <= limit)
        .collect();
    if dims.is_empty() {
        return Err(ReduceError::TooManyDims {
            dims: params.dims.iter().copied().min().unwrap_or(0),
            clips: train.len(),
            rank: limit,
        });
    }
    let total = dims.len() * params.methods.len();
    let mut rows = Vec::with_capacity(2 * total);
    for (m, &method) in params.methods.iter().enumerate() {
        for (i, &p) in dims.iter().enumerate() {
            if progress.is_cancelled() {
                return Err(ReduceError::Cancelled);
            }
            progress.report("fit", m * dims.len() + i, total);
            let started = Instant::now();
            let (model, report) = fit_method(train, method, p, &params.sfpca, progress)?;
            let seconds = started.elapsed().as_secs_f64();
            for (split, set) in [(Split::Train, train), (Split::Test, test)] {
                if set.is_empty() {
                    continue;
                }
                rows.push(CurveRow {
                    method,
                    dims: p,
                    split,
                    errors: reconstruction_errors(set, &model),
                    seconds,
                    sfpca: report.clone(),
                });
            }
        }
    }
    progress.report("fit", total, total);
    Ok(rows)
}

/// Fits one method at `dims` (SFPCA with `sfpca` as settings, cancellable through `progress`).
pub fn fit_method(
    train: &FunctionalSet,
    method: Method,
    dims: usize,
    sfpca: &SfpcaParams,
    progress: &dyn Progress,
) -> Result<(Reduction, Option<SfpcaReport>), ReduceError> {
    if method == Method::Sfpca {
        let mut params = sfpca.clone();
        params.dims = dims;
        let (model, report) = crate::reduce::fit_sfpca(train, &params, |iteration, f| {
            progress.objective(iteration, f);
            !progress.is_cancelled()
        })?;
        Ok((model, Some(report)))
    } else {
        Ok((Reduction::fit(train, method, dims)?, None))
    }
}

/// The rows as CSV with the header `method,dims,split,feature_error,euclidean_error`
/// (and `,seconds` when `with_seconds`).
pub fn curves_csv(rows: &[CurveRow], with_seconds: bool) -> String {
    use std::fmt::Write as _;
    let mut csv = String::from("method,dims,split,feature_error,euclidean_error");
    csv.push_str(if with_seconds { ",seconds\n" } else { "\n" });
    for r in rows {
        let _ = write!(
            csv,
            "{},{},{},{:?},{:?}",
            r.method.name(),
            r.dims,
            r.split.name(),
            r.errors.feature_error,
            r.errors.euclidean_error
        );
        if with_seconds {
            let _ = write!(csv, ",{:?}", r.seconds);
        }
        csv.push('\n');
    }
    csv
}
