//! Reconstruction error against the number of latent dimensions, per method, on training and
//! held-out clips (paper Fig. 3), for one train/test split or k-fold cross-validation.
//!
//! Each model is fitted on the training clips of its fold only (SFPCA weights too) and then
//! measured on both sets, with the definitions of [`reconstruction_errors`].

use std::time::Instant;

use super::{ReconstructionErrors, reconstruction_errors};
use crate::progress::Progress;
use crate::reduce::{
    FunctionalSet, Method, MethodParams, ReduceError, ReductionParams, SfpcaReport, WeightSource,
};

/// Which clips a row of errors was measured on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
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
    /// The methods with their settings (SFPCA's selection among them).
    pub methods: Vec<MethodParams>,
    /// Numbers of latent dimensions; values above every fold's training rank are skipped.
    pub dims: Vec<usize>,
}

impl CurveParams {
    /// FPCA, normalized FPCA and SFPCA (the eq. 7 optimum) at `dims`, with default settings.
    pub fn new(dims: Vec<usize>) -> CurveParams {
        CurveParams {
            methods: [Method::Fpca, Method::Nfpca, Method::Sfpca]
                .map(MethodParams::new)
                .to_vec(),
            dims,
        }
    }
}

/// One fold: the clips the models are fitted on and the held-out ones.
#[derive(Clone, Debug)]
pub struct Fold {
    pub train: FunctionalSet,
    pub test: FunctionalSet,
}

/// One fitted model, measured on one split of one fold.
#[derive(Clone, Debug)]
pub struct CurveRow {
    pub method: Method,
    /// The row's method name: `fpca`, `nfpca`, `sfpca`, `pca` or `sfpca-best`.
    pub name: &'static str,
    /// Its label in figures (`SFPCA best-of` for `sfpca-best`).
    pub label: &'static str,
    /// Where the model's weights came from (`fixed` for every method but SFPCA).
    pub weights: WeightSource,
    pub dims: usize,
    pub split: Split,
    /// 0-based fold (0 for a single split).
    pub fold: usize,
    pub errors: ReconstructionErrors,
    /// Seconds to fit the model (the same on both splits' rows).
    pub seconds: f64,
    /// The optimizer's report, for SFPCA rows.
    pub sfpca: Option<SfpcaReport>,
    /// The optimizer's report, for GPLVM rows.
    pub gplvm: Option<crate::reduce::gplvm::GplvmReport>,
}

/// A seeded random split of `n` clips: `(train, test)` indices, each sorted. The test set has
/// `round(n · test_fraction)` clips (`test_fraction` clamped to 0..0.9).
pub fn train_test_split(n: usize, test_fraction: f64, seed: u64) -> (Vec<usize>, Vec<usize>) {
    let idx = shuffled(n, seed);
    let test = ((n as f64) * test_fraction.clamp(0.0, 0.9)).round() as usize;
    let (t, r) = idx.split_at(test);
    let (mut train, mut test) = (r.to_vec(), t.to_vec());
    train.sort_unstable();
    test.sort_unstable();
    (train, test)
}

/// Seeded k-fold cross-validation of `n` clips: `folds` pairs of sorted `(train, test)`
/// indices; every clip is held out exactly once, test sizes differ by at most one.
pub fn kfold_splits(n: usize, folds: usize, seed: u64) -> Vec<(Vec<usize>, Vec<usize>)> {
    let idx = shuffled(n, seed);
    let folds = folds.max(1);
    (0..folds)
        .map(|f| {
            let (lo, hi) = (f * n / folds, (f + 1) * n / folds);
            let mut test = idx[lo..hi].to_vec();
            let mut train: Vec<usize> = idx[..lo].iter().chain(&idx[hi..]).copied().collect();
            train.sort_unstable();
            test.sort_unstable();
            (train, test)
        })
        .collect()
}

fn shuffled(n: usize, seed: u64) -> Vec<usize> {
    use rand::SeedableRng as _;
    use rand::seq::SliceRandom as _;
    let mut idx: Vec<usize> = (0..n).collect();
    idx.shuffle(&mut rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed));
    idx
}

/// The folds of `set` for the given index pairs.
pub fn make_folds(set: &FunctionalSet, splits: &[(Vec<usize>, Vec<usize>)]) -> Vec<Fold> {
    splits
        .iter()
        .map(|(train, test)| Fold {
            train: set.subset(train),
            test: set.subset(test),
        })
        .collect()
}

/// The largest number of dims worth fitting on every fold: one less than the smallest
/// training set (the centred data has at most that rank).
pub fn max_dims(folds: &[Fold]) -> usize {
    folds
        .iter()
        .map(|f| f.train.len().saturating_sub(1))
        .min()
        .unwrap_or(0)
}

/// Fits every method at every number of dims on each fold's training clips and measures both
/// splits.
///
/// `progress` gets one unit per fitted model (stage `"fit"`) and is polled for
/// cancellation between models and between SFPCA iterations.
pub fn error_curves(
    folds: &[Fold],
    params: &CurveParams,
    progress: &dyn Progress,
) -> Result<Vec<CurveRow>, ReduceError> {
    let limit = max_dims(folds);
    let dims: Vec<usize> = params
        .dims
        .iter()
        .copied()
        .filter(|&p| p >= 1 && p <= limit)
        .collect();
    if dims.is_empty() {
        return Err(ReduceError::TooManyDims {
            dims: params.dims.iter().copied().min().unwrap_or(0),
            clips: folds.iter().map(|f| f.train.len()).min().unwrap_or(0),
            rank: limit,
        });
    }
    let total = folds.len() * dims.len() * params.methods.len();
    let mut rows = Vec::with_capacity(2 * total);
    let mut done = 0;
    for (fold, Fold { train, test }) in folds.iter().enumerate() {
        for method in &params.methods {
            for &p in &dims {
                progress.report("fit", done, total);
                let started = Instant::now();
                let reduction = ReductionParams {
                    method: method.clone(),
                    dims: p,
                };
                let model = reduction.fit(train, progress)?;
                let seconds = started.elapsed().as_secs_f64();
                for (split, set) in [(Split::Train, train), (Split::Test, test)] {
                    if set.is_empty() {
                        continue;
                    }
                    rows.push(CurveRow {
                        method: model.method(),
                        name: model.name(),
                        label: model.label(),
                        weights: model.weight_source(),
                        dims: p,
                        split,
                        fold,
                        errors: reconstruction_errors(set, &model),
                        seconds,
                        sfpca: model.sfpca_report().cloned(),
                        gplvm: model.gplvm().map(|g| g.report()),
                    });
                }
                done += 1;
            }
        }
    }
    progress.report("fit", total, total);
    Ok(rows)
}

/// Mean and sample standard deviation (0 for a single value).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MeanSd {
    pub mean: f64,
    pub sd: f64,
}

impl MeanSd {
    pub fn of(values: &[f64]) -> MeanSd {
        let n = values.len();
        if n == 0 {
            return MeanSd::default();
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let sd = if n > 1 {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        MeanSd { mean, sd }
    }
}

/// The rows of one method, dims and split, summarized over folds.
#[derive(Clone, Debug, PartialEq)]
pub struct CurveSummary {
    pub method: Method,
    pub name: &'static str,
    pub label: &'static str,
    pub dims: usize,
    pub split: Split,
    pub folds: usize,
    /// The weights used, one per fold: `optimum`, or e.g. `ones×2 optimum×3` where folds differ.
    pub weights: String,
    pub feature_error: MeanSd,
    pub euclidean_error: MeanSd,
}

/// Mean ± sd over folds of every (method name, dims, split), in the rows' order.
pub fn summarize(rows: &[CurveRow]) -> Vec<CurveSummary> {
    let mut keys: Vec<(&'static str, usize, Split)> = Vec::new();
    for r in rows {
        let key = (r.name, r.dims, r.split);
        if !keys.contains(&key) {
            keys.push(key);
        }
    }
    keys.into_iter()
        .map(|(name, dims, split)| {
            let mine: Vec<&CurveRow> = rows
                .iter()
                .filter(|r| r.name == name && r.dims == dims && r.split == split)
                .collect();
            let mut counts: Vec<(WeightSource, usize)> = Vec::new();
            for r in &mine {
                match counts.iter_mut().find(|(w, _)| *w == r.weights) {
                    Some((_, c)) => *c += 1,
                    None => counts.push((r.weights, 1)),
                }
            }
            let weights = if counts.len() == 1 {
                counts[0].0.name().to_string()
            } else {
                counts
                    .iter()
                    .map(|(w, c)| format!("{}×{c}", w.name()))
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            let of = |f: fn(&ReconstructionErrors) -> f64| {
                MeanSd::of(&mine.iter().map(|r| f(&r.errors)).collect::<Vec<_>>())
            };
            CurveSummary {
                method: mine[0].method,
                name,
                label: mine[0].label,
                dims,
                split,
                folds: mine.len(),
                weights,
                feature_error: of(|e| e.feature_error),
                euclidean_error: of(|e| e.euclidean_error),
            }
        })
        .collect()
}

/// Optional CSV columns of [`curves_csv`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CsvColumns {
    /// `fold` after `split`.
    pub fold: bool,
    /// `seconds` last.
    pub seconds: bool,
}

/// The rows as CSV with the header `method,weights,dims,split[,fold],feature_error,
/// euclidean_error[,seconds]`.
pub fn curves_csv(rows: &[CurveRow], columns: CsvColumns) -> String {
    use std::fmt::Write as _;
    let mut csv = String::from("method,weights,dims,split");
    if columns.fold {
        csv.push_str(",fold");
    }
    csv.push_str(",feature_error,euclidean_error");
    csv.push_str(if columns.seconds { ",seconds\n" } else { "\n" });
    for r in rows {
        let _ = write!(
            csv,
            "{},{},{},{}",
            r.name,
            r.weights.name(),
            r.dims,
            r.split.name()
        );
        if columns.fold {
            let _ = write!(csv, ",{}", r.fold);
        }
        let _ = write!(
            csv,
            ",{:?},{:?}",
            r.errors.feature_error, r.errors.euclidean_error
        );
        if columns.seconds {
            let _ = write!(csv, ",{:?}", r.seconds);
        }
        csv.push('\n');
    }
    csv
}
