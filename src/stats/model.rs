//! The motion model of one primitive (paper section 5): a reduction of the spatial curves, a
//! temporal model of the warps and a Gaussian mixture over the joint latent vector.
//!
//! The latent vector of a clip is `x = [s_1 … s_p, λ t_1 … λ t_q]`: its `p` spatial scores
//! (the reduction's coordinates) followed by its `q` temporal scores scaled by
//! `λ = sqrt(mean spatial variance / mean temporal variance)`, so that a temporal coordinate
//! varies as much as an average spatial one and neither block dominates the mixture.

use rand::Rng;

use super::StatsError;
use super::gmm::{Gmm, GmmParams};
use super::select::{BicSearch, CandidateScore, default_component_range, select_by_bic_with};
use super::temporal::{TemporalError, TemporalModel, TemporalParams, output_times};
use crate::database::Primitive;
use crate::functional::BSplineBasis;
use crate::motion::{Skeleton, Take};
use crate::progress::Progress;
use crate::reduce::{
    FittedReduction, FunctionalSet, InvalidReduction, Method, ReductionParams, SfpcaReport,
};

/// How to build a model.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ModelParams {
    /// The spatial reduction: method, its settings and dims (dims capped at clips − 1).
    pub reduction: ReductionParams,
    pub temporal: TemporalParams,
    pub gmm: GmmParams,
    /// Candidate component counts; `None`: [`default_component_range`].
    pub components: Option<(usize, usize)>,
}

impl ModelParams {
    pub fn new(method: Method, dims: usize) -> ModelParams {
        ModelParams {
            reduction: ReductionParams::new(method, dims),
            temporal: TemporalParams::default(),
            gmm: GmmParams::new(1),
            components: None,
        }
    }

    /// The candidate component counts for a mixture of `points` latent vectors of `dims`:
    /// [`Self::components`] or [`default_component_range`].
    pub fn component_range(&self, points: usize, dims: usize) -> std::ops::RangeInclusive<usize> {
        match self.components {
            Some((a, b)) => a..=b,
            None => default_component_range(points, dims),
        }
    }
}

/// Where a model's training data came from.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SourceSummary {
    pub database: String,
    pub primitive: String,
    pub files: Vec<String>,
    /// Total size of the distinct source BVH files.
    pub bytes: u64,
    pub clips: Vec<String>,
}

/// Why a model read from a file is not used ([`MotionModel::validate`]).
#[derive(Debug, thiserror::Error)]
pub enum InvalidModel {
    #[error("the skeleton is malformed (parents, bone vectors or height)")]
    Skeleton,
    #[error("the frame time must be a positive number")]
    FrameTime,
    #[error("{frames} canonical frames and K = {basis_size} do not make a spline basis")]
    Basis { frames: usize, basis_size: usize },
    #[error(transparent)]
    Reduction(#[from] InvalidReduction),
    #[error(transparent)]
    Temporal(#[from] TemporalError),
    #[error("the temporal scale must be a positive number")]
    TemporalScale,
    #[error(transparent)]
    Mixture(#[from] StatsError),
    #[error("a mixture of {mixture} dims for {latent} latent dims")]
    MixtureDims { mixture: usize, latent: usize },
    #[error("the training latent vectors are malformed")]
    TrainingLatent,
}

/// A fitted motion model.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MotionModel {
    pub name: String,
    pub skeleton: Skeleton,
    pub frame_time: f64,
    /// Canonical frames T.
    pub frames: usize,
    /// B-spline basis size K (equally spaced knots on [0, 1]).
    pub basis_size: usize,
    pub knots: Vec<f64>,
    pub reduction: FittedReduction,
    pub temporal: TemporalModel,
    /// λ of the module docs.
    pub temporal_scale: f64,
    pub gmm: Gmm,
    pub gmm_scores: Vec<CandidateScore>,
    pub params: ModelParams,
    pub source: SourceSummary,
    /// Latent vectors of the training clips (N × latent dims).
    pub training_latent: Vec<f64>,
    /// For a primitive of stance steps: its stance foot and step kinds (walk synthesis and
    /// foot locking use them).
    pub steps: Option<crate::database::StepInfo>,
}

/// A decoded clip: root translation and unit quaternions per output frame.
#[derive(Clone, Debug, PartialEq)]
pub struct SampledClip {
    pub latent: Vec<f64>,
    /// The mixture component it was drawn from, if drawn.
    pub component: Option<usize>,
    /// Output frames × D features (root, then w, x, y, z per joint).
    pub features: Vec<f64>,
    pub num_frames: usize,
}

impl MotionModel {
    /// Builds the model of a prepared primitive.
    pub fn build(
        primitive: &Primitive,
        database: &str,
        params: &ModelParams,
        progress: &dyn Progress,
    ) -> Result<MotionModel, StatsError> {
        let set = FunctionalSet::from_primitive(primitive, None);
        let n = set.len();
        let dims = params.reduction.dims.min(n.saturating_sub(1)).max(1);
        progress.report("reduce", 0, 3);
        let reduction = params.reduction.with_dims(dims).fit(&set, progress)?;
        progress.report("temporal", 1, 3);
        let warps: Vec<Vec<f64>> = primitive.clips.iter().map(|c| c.warp.clone()).collect();
        let temporal = TemporalModel::fit(&warps, &params.temporal)?;
        let mean_spatial = reduction.variances().iter().sum::<f64>() / dims as f64;
        let temporal_scale = if temporal.dims() > 0 {
            let mean_t = temporal.variances.iter().sum::<f64>() / temporal.dims() as f64;
            (mean_spatial / mean_t.max(1e-300)).sqrt()
        } else {
            1.0
        };
        let mut model = MotionModel {
            name: primitive.name.clone(),
            skeleton: primitive.skeleton.clone(),
            frame_time: primitive.frame_time,
            frames: primitive.frames,
            basis_size: primitive.basis_size,
            knots: BSplineBasis::new(primitive.basis_size)
                .map(|b| b.knots().to_vec())
                .unwrap_or_default(),
            reduction,
            temporal,
            temporal_scale,
            gmm: Gmm::new(vec![1.0], vec![vec![0.0]], vec![vec![1.0]])?,
            gmm_scores: Vec::new(),
            params: params.clone(),
            source: source_summary(primitive, database),
            training_latent: Vec::new(),
            steps: primitive.steps.clone(),
        };
        let mut latent = Vec::with_capacity(n * model.latent_dims());
        for i in 0..n {
            latent.extend(model.encode(set.clip(i), &primitive.clips[i].warp));
        }
        if progress.is_cancelled() {
            return Err(StatsError::Cancelled);
        }
        progress.report("mixture", 2, 3);
        let selection = select_by_bic_with(
            &latent,
            model.latent_dims(),
            params.component_range(n, model.latent_dims()),
            &params.gmm,
            &BicSearch::default(),
        )?;
        model.gmm = selection.gmm;
        model.gmm_scores = selection.scores;
        model.training_latent = latent;
        progress.report("done", 3, 3);
        Ok(model)
    }

    /// What the SFPCA optimizer did (SFPCA models only).
    pub fn sfpca_report(&self) -> Option<&SfpcaReport> {
        self.reduction.sfpca_report()
    }

    /// Checks that every field is consistent and finite: what [`super::decode_model`] runs on
    /// every file, so a corrupted model is a clear error, never NaN output. The mixture is
    /// rebuilt from its parameters (its Cholesky factors are not trusted).
    pub fn validate(&mut self) -> Result<(), InvalidModel> {
        let sk = &self.skeleton;
        let nj = sk.num_joints();
        if nj == 0
            || sk.joints.iter().enumerate().any(|(j, joint)| {
                joint.parent.is_some_and(|p| p >= j)
                    || (j > 0 && joint.parent.is_none())
                    || !joint.bone.is_finite()
            })
            || sk
                .end_sites
                .iter()
                .any(|e| e.parent >= nj || !e.offset.is_finite())
            || !(sk.height.is_finite() && sk.height > 0.0)
        {
            return Err(InvalidModel::Skeleton);
        }
        let d = crate::motion::features::dims(sk);
        if !(self.frame_time.is_finite() && self.frame_time > 0.0) {
            return Err(InvalidModel::FrameTime);
        }
        if self.frames < 2
            || self.frames < self.basis_size
            || BSplineBasis::new(self.basis_size).is_none()
        {
            return Err(InvalidModel::Basis {
                frames: self.frames,
                basis_size: self.basis_size,
            });
        }
        self.reduction.validate(self.basis_size, d)?;
        self.temporal.validate(self.frames)?;
        if !(self.temporal_scale.is_finite() && self.temporal_scale > 0.0) {
            return Err(InvalidModel::TemporalScale);
        }
        self.gmm = self.gmm.revalidated()?;
        let dims = self.latent_dims();
        if self.gmm.dims != dims {
            return Err(InvalidModel::MixtureDims {
                mixture: self.gmm.dims,
                latent: dims,
            });
        }
        if !self.training_latent.len().is_multiple_of(dims)
            || self.training_latent.iter().any(|v| !v.is_finite())
        {
            return Err(InvalidModel::TrainingLatent);
        }
        Ok(())
    }

    /// Why this model does not fit `primitive` (its skeleton, K or T), if it does not: a model
    /// is only attached to a primitive it was built for.
    pub fn mismatch(&self, primitive: &Primitive) -> Option<String> {
        let tol = 1e-6 * self.skeleton.height.max(1.0);
        if let Some(d) = self.skeleton.structure_difference(&primitive.skeleton, tol) {
            return Some(format!("another skeleton: {d}"));
        }
        if self.basis_size != primitive.basis_size {
            return Some(format!(
                "K = {} basis functions, the primitive has K = {}",
                self.basis_size, primitive.basis_size
            ));
        }
        if self.frames != primitive.frames {
            return Some(format!(
                "T = {} canonical frames, the primitive has T = {}",
                self.frames, primitive.frames
            ));
        }
        None
    }

    /// A primitive made from the model alone, so a model opened without its database can be
    /// browsed, sampled and exported: its training clips as the model reconstructs them (the
    /// latent vectors back-projected by eq. 6, at the canonical frames, with their warps).
    /// Clip names say they are reconstructions.
    pub fn training_primitive(&self, source: &str) -> Primitive {
        let n = self.num_training_clips();
        let (p, l, d) = (
            self.spatial_dims(),
            self.latent_dims(),
            self.reduction.feature_dims(),
        );
        let times: Vec<f64> = (0..self.frames).map(|t| t as f64).collect();
        let mut features = Vec::with_capacity(n * self.frames * d);
        let mut coefficients = Vec::with_capacity(n * self.basis_size * d);
        let mut clips = Vec::with_capacity(n);
        for (i, latent) in self
            .training_latent
            .chunks_exact(l.max(1))
            .take(n)
            .enumerate()
        {
            let c = self.reduction.back_project(&latent[..p]);
            features.extend(self.curves_at(&c, &times));
            coefficients.extend(c);
            let warp = self.warp(latent);
            let end = warp.last().map_or(0.0, |w| w.ceil().max(0.0)) as usize + 1;
            clips.push(crate::database::ClipInfo {
                name: format!("training clip {i} (reconstructed)"),
                source: source.to_string(),
                start: 0,
                end,
                placement: crate::motion::Placement::identity(),
                warp,
                alignment_cost: 0.0,
            });
        }
        Primitive {
            name: self.name.clone(),
            skeleton: self.skeleton.clone(),
            frame_time: self.frame_time,
            clips,
            reference: 0,
            reference_choice: crate::database::ReferenceChoice::default(),
            frames: self.frames,
            dims: d,
            features,
            basis_size: self.basis_size,
            knee: None,
            coefficients,
            max_bone_difference: 0.0,
            build_seconds: 0.0,
            steps: self.steps.clone(),
        }
    }

    /// Output frames of the longest clip the temporal model decodes.
    pub fn longest_clip_frames(&self) -> usize {
        let t = &self.temporal;
        ((t.max_length.max(t.min_length) - 1.0).round().max(0.0) as usize) + 1
    }

    pub fn spatial_dims(&self) -> usize {
        self.reduction.dims()
    }

    pub fn latent_dims(&self) -> usize {
        self.reduction.dims() + self.temporal.dims()
    }

    pub fn num_training_clips(&self) -> usize {
        self.training_latent.len() / self.latent_dims().max(1)
    }

    /// The standard deviation of each latent coordinate over the training clips' PCA
    /// (spatial: √variance; temporal: λ √variance). Sliders and `--latent` use these units.
    pub fn latent_std(&self) -> Vec<f64> {
        let mut s: Vec<f64> = self
            .reduction
            .variances()
            .iter()
            .map(|v| v.sqrt())
            .collect();
        s.extend(
            self.temporal
                .variances
                .iter()
                .map(|v| v.sqrt() * self.temporal_scale),
        );
        s
    }

    /// Latent vector from coordinates in standard deviations (missing ones are 0).
    pub fn latent_from_std(&self, units: &[f64]) -> Vec<f64> {
        self.latent_std()
            .iter()
            .enumerate()
            .map(|(i, s)| units.get(i).copied().unwrap_or(0.0) * s)
            .collect()
    }

    /// The inverse of [`MotionModel::latent_from_std`]: coordinates in standard deviations.
    pub fn std_units(&self, latent: &[f64]) -> Vec<f64> {
        latent
            .iter()
            .zip(self.latent_std())
            .map(|(x, s)| if s > 0.0 { x / s } else { 0.0 })
            .collect()
    }

    /// The latent vector of a clip given by its coefficients (K × D) and warp.
    pub fn encode(&self, coefficients: &[f64], warp: &[f64]) -> Vec<f64> {
        let mut x = self.reduction.project(coefficients);
        x.extend(
            self.temporal
                .project(warp)
                .into_iter()
                .map(|t| t * self.temporal_scale),
        );
        x
    }

    /// The warp of a latent vector.
    pub fn warp(&self, latent: &[f64]) -> Vec<f64> {
        let p = self.spatial_dims();
        let t: Vec<f64> = latent[p.min(latent.len())..]
            .iter()
            .map(|v| v / self.temporal_scale)
            .collect();
        self.temporal.warp(&t)
    }

    /// Decodes a latent vector to a clip at the source frame rate: spatial curves by eq. 6,
    /// output frames placed by the sampled warp, quaternions normalized.
    pub fn decode(&self, latent: &[f64]) -> SampledClip {
        let p = self.spatial_dims();
        let coefficients = self.reduction.back_project(&latent[..p.min(latent.len())]);
        let times = output_times(&self.warp(latent));
        let features = self.curves_at(&coefficients, &times);
        SampledClip {
            latent: latent.to_vec(),
            component: None,
            num_frames: times.len(),
            features,
        }
    }

    /// Features at canonical times (in canonical frames), quaternions normalized.
    pub fn curves_at(&self, coefficients: &[f64], times: &[f64]) -> Vec<f64> {
        let d = self.reduction.feature_dims();
        let basis = BSplineBasis::new(self.basis_size).expect("a model's basis is valid");
        let mut out = vec![0.0; times.len() * d];
        for (row, tau) in out.chunks_exact_mut(d).zip(times) {
            self.raw_row_into(&basis, coefficients, *tau, row);
            normalize_quaternions(row);
        }
        out
    }

    /// The spline curves of `coefficients` at canonical time `tau` (in canonical frames),
    /// quaternions *not* normalized: linear in the coefficients.
    pub fn raw_row_into(
        &self,
        basis: &BSplineBasis,
        coefficients: &[f64],
        tau: f64,
        row: &mut [f64],
    ) {
        let d = row.len();
        let denom = (self.frames.max(2) - 1) as f64;
        row.iter_mut().for_each(|v| *v = 0.0);
        let (span, values) = basis.nonzero((tau / denom).clamp(0.0, 1.0));
        for (r, b) in values.iter().enumerate() {
            let c = &coefficients[(span - 3 + r) * d..(span - 2 + r) * d];
            for (o, v) in row.iter_mut().zip(c) {
                *o += b * v;
            }
        }
    }

    /// Draws a clip from the mixture (or from one component).
    pub fn sample(&self, rng: &mut impl Rng, component: Option<usize>) -> SampledClip {
        let mut x = vec![0.0; self.latent_dims()];
        let c = match component {
            Some(c) => {
                self.gmm.sample_component(c, rng, &mut x);
                c
            }
            None => self.gmm.sample(rng, &mut x),
        };
        let mut clip = self.decode(&x);
        clip.component = Some(c);
        clip
    }

    /// `log P(x)` under the mixture.
    pub fn log_likelihood(&self, latent: &[f64]) -> f64 {
        self.gmm.log_density(latent)
    }

    /// The `percent`-th percentile of the training clips' log-likelihoods (what a synthesized
    /// clip below it is warned about: the data hardly contain it).
    pub fn log_likelihood_percentile(&self, percent: usize) -> f64 {
        let mut ll = self.training_log_likelihoods();
        ll.sort_by(f64::total_cmp);
        ll.get(ll.len() * percent.min(100) / 100)
            .or(ll.last())
            .copied()
            .unwrap_or(f64::NEG_INFINITY)
    }

    /// `log P(x)` of every training clip.
    pub fn training_log_likelihoods(&self) -> Vec<f64> {
        self.training_latent
            .chunks(self.latent_dims())
            .map(|x| self.gmm.log_density(x))
            .collect()
    }

    /// A decoded clip as a [`Take`] on the model's skeleton (root at the origin, facing the
    /// canonical direction).
    pub fn to_take(&self, clip: &SampledClip) -> Take {
        let d = self.reduction.feature_dims();
        crate::motion::features::take_from_features(
            &self.skeleton,
            self.frame_time,
            &clip.features[..clip.num_frames * d],
        )
    }

    /// Writes a decoded clip as BVH (ZXY rotations, atomically).
    pub fn write_bvh(&self, clip: &SampledClip, path: &std::path::Path) -> std::io::Result<()> {
        write_take(&self.to_take(clip), path)
    }

    /// A decoded clip as a take with its stance foot pinned (foot locking,
    /// [`crate::motion::lock_feet`]); without a known stance side only the contacts found on
    /// the clip are locked.
    pub fn foot_locked_take(&self, clip: &SampledClip) -> Take {
        let mut take = self.to_take(clip);
        let stance = vec![self.steps.as_ref().map(|s| s.stance); take.num_frames()];
        crate::motion::lock_feet(
            &mut take,
            &stance,
            &crate::motion::FootLockParams::default(),
        );
        take
    }

    /// Bytes of the source BVH files per byte of `model_bytes`.
    pub fn compression_ratio(&self, model_bytes: usize) -> f64 {
        self.source.bytes as f64 / model_bytes.max(1) as f64
    }
}

/// Writes a take as BVH or `.glb` by the path's extension (atomically); refuses non-finite
/// values, so no file with `NaN` or `inf` is ever written.
pub fn write_take(take: &Take, path: &std::path::Path) -> std::io::Result<()> {
    crate::export::write_take(take, path, &crate::export::ExportOptions::default()).map_err(|e| {
        match e {
            crate::export::ExportError::Io { source, .. } => source,
            other => std::io::Error::new(std::io::ErrorKind::InvalidData, other.to_string()),
        }
    })
}

/// A take as BVH text (ZXY rotations), refused with `InvalidData` when any value is
/// non-finite: nothing non-finite ever reaches a BVH file.
pub fn take_bvh_bytes(take: &Take) -> std::io::Result<Vec<u8>> {
    crate::export::bvh_bytes(take)
}

/// Normalizes each joint's quaternion of a feature row in place.
pub fn normalize_quaternions(row: &mut [f64]) {
    for q in row[3..].chunks_exact_mut(4) {
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        if n > 1e-12 {
            q.iter_mut().for_each(|v| *v /= n);
        } else {
            q.copy_from_slice(&[1.0, 0.0, 0.0, 0.0]);
        }
    }
}

fn source_summary(p: &Primitive, database: &str) -> SourceSummary {
    let mut files: Vec<String> = p.clips.iter().map(|c| c.source.clone()).collect();
    files.sort();
    files.dedup();
    let bytes = files
        .iter()
        .filter_map(|f| std::fs::metadata(f).ok())
        .map(|m| m.len())
        .sum();
    SourceSummary {
        database: database.to_string(),
        primitive: p.name.clone(),
        files,
        bytes,
        clips: p.clips.iter().map(|c| c.name.clone()).collect(),
    }
}

/// Builds several primitives' models in parallel, the largest expected work first
/// ([`super::map_largest_first`]); the results in the primitives' order. `progress` has one
/// entry per primitive.
pub fn build_models(
    primitives: &[&Primitive],
    database: &str,
    params: &ModelParams,
    progress: &[&dyn Progress],
) -> Vec<Result<MotionModel, StatsError>> {
    assert_eq!(
        primitives.len(),
        progress.len(),
        "build_models: one progress per primitive"
    );
    let method = params.reduction.method.method();
    super::map_largest_first(
        primitives,
        |p| super::expected_build_seconds(p, method),
        |i, p| MotionModel::build(p, database, params, progress[i]),
    )
}
