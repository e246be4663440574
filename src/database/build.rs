//! Preparing a primitive: load → cut → root-normalize → reference → DTW → resample →
//! quaternion continuity → features → B-spline coefficients (finding, loading and cutting the
//! source takes: `sources.rs`).

use std::sync::atomic::Ordering;
use std::time::Instant;

use glam::{DQuat, DVec3};
use rayon::prelude::*;

use super::config::{
    BasisSetting, DatabaseConfig, PrimitiveConfig, ReferenceChoice, Rule, side_name,
};
use super::sources::{Loaded, Source, at_rate, cut, load_take, sources};
use super::{DatabaseError, Progress};
use crate::functional::{BSplineBasis, KneeChoice, SplineFitter, choose_basis_size, smooth_warp};
use crate::motion::{
    Clip, Placement, Skeleton, align, align_across_clips, features, make_continuous,
    normalize_root, resample,
};

/// Where a clip came from and how it was aligned.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ClipInfo {
    pub name: String,
    pub source: String,
    /// Source frames `start..end` (end exclusive).
    pub start: usize,
    pub end: usize,
    /// The transform root normalization removed.
    pub placement: Placement,
    /// For each canonical frame, the source-frame time within the clip (0 = `start`).
    pub warp: Vec<f64>,
    /// Mean DTW cost per path step against the reference (squared file units summed over joints).
    pub alignment_cost: f64,
}

/// A prepared primitive: aligned clips as features and as B-spline coefficients.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Primitive {
    pub name: String,
    pub skeleton: Skeleton,
    pub frame_time: f64,
    pub clips: Vec<ClipInfo>,
    /// Index of the reference clip.
    pub reference: usize,
    pub reference_choice: ReferenceChoice,
    /// Canonical frames T (the reference's length).
    pub frames: usize,
    /// Feature dimensions D = 3 + 4 J.
    pub dims: usize,
    /// Aligned features, N × T × D row-major.
    pub features: Vec<f64>,
    /// Basis functions K.
    pub basis_size: usize,
    /// The K-vs-RMSE curve when K was chosen automatically.
    pub knee: Option<KneeChoice>,
    /// Spline coefficients, N × K × D row-major (per clip, K rows of D).
    pub coefficients: Vec<f64>,
    /// Largest difference of a bone vector between a source file and the first one.
    pub max_bone_difference: f64,
    pub build_seconds: f64,
    /// For stance steps: the stance foot and the step kinds kept (start / cycle / end).
    pub steps: Option<StepInfo>,
}

/// What a primitive of stance steps is made of (walk synthesis and foot locking need it).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepInfo {
    /// The stance foot.
    pub stance: crate::motion::Side,
    pub kinds: Vec<crate::motion::StepKind>,
}

impl Primitive {
    pub fn num_clips(&self) -> usize {
        self.clips.len()
    }

    /// Features of clip `n` (T × D).
    pub fn clip_features(&self, n: usize) -> &[f64] {
        let s = self.frames * self.dims;
        &self.features[n * s..(n + 1) * s]
    }

    /// The floor height on the up axis: the median over up to 64 evenly spaced clips of each
    /// clip's lowest foot point ([`crate::motion::lowest_foot_point`]); a median, so that one
    /// clip with a dipping foot or a raised root does not move the ground under the others.
    pub fn floor_height(&self) -> f64 {
        const FLOOR_CLIPS: usize = 64;
        let sk = &self.skeleton;
        let n = self.num_clips();
        let step = n.div_ceil(FLOOR_CLIPS).max(1);
        let mut lowest: Vec<f64> = (0..n)
            .step_by(step)
            .map(|i| {
                let c =
                    crate::motion::features::clip_positions(sk, self.clip_features(i), self.frames);
                crate::motion::lowest_foot_point(sk, std::iter::once((&c[..], glam::DVec3::ZERO)))
            })
            .collect();
        if lowest.is_empty() {
            return 0.0;
        }
        lowest.sort_by(f64::total_cmp);
        lowest[lowest.len() / 2]
    }

    /// Coefficients of clip `n` (K × D).
    pub fn clip_coefficients(&self, n: usize) -> &[f64] {
        let s = self.basis_size * self.dims;
        &self.coefficients[n * s..(n + 1) * s]
    }

    /// The primitive restricted to some clips (in the given order), e.g. a training split.
    /// The canonical time axis stays the one of the full primitive's reference.
    pub fn subset(&self, indices: &[usize]) -> Primitive {
        Primitive {
            clips: indices.iter().map(|&i| self.clips[i].clone()).collect(),
            reference: indices
                .iter()
                .position(|&i| i == self.reference)
                .unwrap_or(0),
            features: indices
                .iter()
                .flat_map(|&i| self.clip_features(i).iter().copied())
                .collect(),
            coefficients: indices
                .iter()
                .flat_map(|&i| self.clip_coefficients(i).iter().copied())
                .collect(),
            ..self.clone()
        }
    }

    pub fn basis(&self) -> BSplineBasis {
        BSplineBasis::new(self.basis_size).expect("K ≥ 4 by construction")
    }

    /// The Gram matrix of the basis (paper eq. 5).
    pub fn gram(&self) -> faer::Mat<f64> {
        self.basis().gram()
    }

    pub fn fps(&self) -> f64 {
        if self.frame_time > 0.0 {
            1.0 / self.frame_time
        } else {
            0.0
        }
    }
}

/// All prepared primitives of a database.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PreparedDatabase {
    pub name: String,
    pub primitives: Vec<Primitive>,
}

impl PreparedDatabase {
    pub fn primitive(&self, name: &str) -> Result<&Primitive, DatabaseError> {
        self.primitives
            .iter()
            .find(|p| p.name == name)
            .ok_or_else(|| DatabaseError::UnknownPrimitive(name.to_string()))
    }
}

/// Builds every primitive of the database.
pub fn build_database(
    config: &DatabaseConfig,
    progress: &dyn Progress,
) -> Result<PreparedDatabase, DatabaseError> {
    let mut primitives = Vec::with_capacity(config.primitives.len());
    for p in &config.primitives {
        match build_primitive(config, p, progress) {
            Ok(built) => primitives.push(built),
            Err(DatabaseError::NoClips { .. }) if p.optional => {}
            Err(e) => return Err(e),
        }
    }
    if primitives.is_empty() {
        return Err(DatabaseError::Empty {
            path: config.path.clone(),
        });
    }
    Ok(PreparedDatabase {
        name: config.display_name(),
        primitives,
    })
}

/// A clip resampled to canonical frames: root, rotations, warp, DTW cost.
type Aligned = (Vec<DVec3>, Vec<DQuat>, Vec<f64>, f64);

/// Builds one primitive.
pub fn build_primitive(
    config: &DatabaseConfig,
    p: &PrimitiveConfig,
    progress: &dyn Progress,
) -> Result<Primitive, DatabaseError> {
    let started = Instant::now();
    let sources = sources(config, p)?;
    let total = sources.len();
    let fps = match p.fps {
        Some(f) => Some(f),
        None => config.target_fps()?,
    };
    // 1. Load and cut, in parallel.
    let mut loaded = load_and_cut(p, &sources, fps, progress)?;
    // 2. One skeleton per primitive.
    let (skeleton, frame_time, max_bone_difference) = one_skeleton(config, p, &mut loaded)?;
    let nj = skeleton.num_joints();
    // 3. Clips: continuity within, root normalization.
    let mut clips: Vec<Clip> = Vec::new();
    for (path, take, ranges) in &loaded {
        for (s, e, name) in ranges {
            if e - s < 2 {
                continue;
            }
            let mut clip = Clip::from_take(take, *s, *e, name.clone(), path.display().to_string());
            make_continuous(&mut clip.rotations, nj);
            clip.placement = normalize_root(&skeleton, &mut clip.root, &mut clip.rotations);
            clips.push(clip);
        }
    }
    if clips.is_empty() {
        let what = match p.rule {
            Rule::Steps => format!("no {}-stance step was found", side_name(p.side)),
            _ => "no clip".to_string(),
        };
        return Err(DatabaseError::NoClips {
            primitive: p.name.clone(),
            message: format!("{what} in {total} file(s)"),
        });
    }
    if progress.is_cancelled() {
        return Err(DatabaseError::Cancelled);
    }
    // 4–6. Reference clip, DTW onto it, continuity across clips.
    let (reference, frames, aligned, rotations) = align_clips(p, &skeleton, &clips, progress)?;
    // 7. Features N × T × D.
    let dims = features::dims(&skeleton);
    let mut feature_data = vec![0.0; clips.len() * frames * dims];
    for (n, (a, rot)) in aligned.iter().zip(&rotations).enumerate() {
        for t in 0..frames {
            let o = (n * frames + t) * dims;
            features::write_frame(
                a.0[t],
                &rot[t * nj..(t + 1) * nj],
                &mut feature_data[o..o + dims],
            );
        }
    }
    // 8. K and the fit.
    progress.report(&format!("{}: fitting splines", p.name), 0, 1);
    let (basis_size, knee) = match p.basis {
        BasisSetting::Fixed(k) => (k, None),
        BasisSetting::Auto => {
            let choice = choose_basis_size(&skeleton, &feature_data, frames, p.max_basis)
                .map_err(|e| DatabaseError::primitive(&p.name, e.to_string()))?;
            (choice.chosen, Some(choice))
        }
    };
    let fitter = SplineFitter::new(basis_size, frames)
        .map_err(|e| DatabaseError::primitive(&p.name, e.to_string()))?;
    let coefficients: Vec<f64> = feature_data
        .par_chunks_exact(frames * dims)
        .flat_map_iter(|c| fitter.fit(c, dims))
        .collect();
    let infos = clips
        .iter()
        .zip(aligned)
        .map(|(c, (_, _, warp, cost))| ClipInfo {
            name: c.name.clone(),
            source: c.source.clone(),
            start: c.start,
            end: c.end,
            placement: c.placement,
            warp,
            alignment_cost: cost,
        })
        .collect();
    progress.report(&format!("{}: done", p.name), 1, 1);
    Ok(Primitive {
        name: p.name.clone(),
        skeleton,
        frame_time,
        clips: infos,
        reference,
        reference_choice: p.reference,
        frames,
        dims,
        features: feature_data,
        basis_size,
        knee,
        coefficients,
        max_bone_difference,
        build_seconds: started.elapsed().as_secs_f64(),
        steps: match (p.rule, p.side) {
            (Rule::Steps, Some(stance)) => Some(StepInfo {
                stance,
                kinds: p.kinds.clone(),
            }),
            _ => None,
        },
    })
}

/// Stage 1: every source read (at the database's rate), cut into clip ranges, and mirrored
/// where asked, in parallel.
fn load_and_cut(
    p: &PrimitiveConfig,
    sources: &[Source],
    fps: Option<f64>,
    progress: &dyn Progress,
) -> Result<Vec<Loaded>, DatabaseError> {
    let done = std::sync::atomic::AtomicUsize::new(0);
    let total = sources.len();
    progress.report(&format!("{}: reading", p.name), 0, total);
    let loaded: Vec<Loaded> = sources
        .par_iter()
        .map(|(path, segments)| {
            if progress.is_cancelled() {
                return Err(DatabaseError::Cancelled);
            }
            let (take, segments) = at_rate(load_take(path, p)?, fps, segments);
            let segments = &segments;
            let ranges = cut(&take, path, p, segments)?;
            let mut out = Vec::new();
            if p.mirror {
                let mirror = crate::motion::mirrored(&take).map_err(|e| DatabaseError::Motion {
                    path: path.clone(),
                    message: format!("mirror = true: {e}"),
                })?;
                let ranges = cut(&mirror, path, p, segments)?
                    .into_iter()
                    .map(|(s, e, name)| (s, e, format!("{name}~mirror")))
                    .collect();
                out.push((path.clone(), mirror, ranges));
            }
            out.insert(0, (path.clone(), take, ranges));
            let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress.report(&format!("{}: reading", p.name), d, total);
            Ok(out)
        })
        .collect::<Result<Vec<Vec<Loaded>>, DatabaseError>>()?
        .into_iter()
        .flatten()
        .collect();
    Ok(loaded)
}

/// Stage 2: the first take's skeleton for the whole primitive; every other take must have its
/// topology (through the name map) and is converted to its units. Returns the skeleton, the
/// frame time and the largest bone-length difference between the takes.
fn one_skeleton(
    config: &DatabaseConfig,
    p: &PrimitiveConfig,
    loaded: &mut [Loaded],
) -> Result<(crate::motion::Skeleton, f64, f64), DatabaseError> {
    let (first_path, first_take, _) = loaded
        .first()
        .ok_or_else(|| DatabaseError::primitive(&p.name, "no source files"))?;
    let (first_path, skeleton, frame_time) = (
        first_path.clone(),
        first_take.skeleton.clone(),
        first_take.frame_time,
    );
    let names = config.name_map();
    let mut max_bone_difference: f64 = 0.0;
    for (path, take, _) in &mut loaded[1..] {
        let mismatch = names
            .topology_difference(&skeleton, &take.skeleton)
            .map_or_else(
                || {
                    take.convert_units(skeleton.units)
                        .err()
                        .map(|e| e.to_string())
                },
                Some,
            );
        if let Some(reason) = mismatch {
            return Err(DatabaseError::MixedSkeletons {
                primitive: p.name.clone(),
                first: first_path.clone(),
                file: path.clone(),
                reason,
            });
        }
        for (a, b) in skeleton.joints.iter().zip(&take.skeleton.joints).skip(1) {
            max_bone_difference = max_bone_difference.max((a.bone - b.bone).length());
        }
    }
    Ok((skeleton, frame_time, max_bone_difference))
}

/// Stages 4–6: the reference clip, every clip time-aligned onto it by DTW (the warp made
/// smooth: DTW's staircase would repeat and skip source frames) and resampled along it, and
/// the rotations made continuous across clips. Returns the reference, its frames, the aligned
/// clips and their rotations.
#[allow(clippy::type_complexity)]
fn align_clips(
    p: &PrimitiveConfig,
    skeleton: &crate::motion::Skeleton,
    clips: &[Clip],
    progress: &dyn Progress,
) -> Result<(usize, usize, Vec<Aligned>, Vec<Vec<DQuat>>), DatabaseError> {
    let nj = skeleton.num_joints();
    progress.report(&format!("{}: aligning", p.name), 0, clips.len());
    let positions: Vec<Vec<DVec3>> = clips.par_iter().map(|c| c.positions(skeleton)).collect();
    let reference = choose_reference(clips, &positions, nj, p.reference, progress)?;
    let frames = clips[reference].num_frames();
    if frames < 4 {
        return Err(DatabaseError::primitive(
            &p.name,
            format!("the reference clip has {frames} frames; cubic B-splines need at least 4"),
        ));
    }
    // 5. DTW onto the reference, the warp made smooth (DTW's staircase would repeat and skip
    //    source frames), and resampling along it.
    let aligned: Vec<Aligned> = clips
        .par_iter()
        .zip(&positions)
        .map(|(clip, pos)| {
            let a = align(&positions[reference], pos, nj);
            let last = clip.num_frames().saturating_sub(1) as f64;
            let warp = smooth_warp(&a.warp, last);
            let (root, rot) = resample(&clip.root, &clip.rotations, nj, &warp);
            (root, rot, warp, a.cost)
        })
        .collect();
    let mut rotations: Vec<Vec<DQuat>> = aligned.iter().map(|a| a.1.clone()).collect();
    // 6. Continuity across clips, towards the mean.
    align_across_clips(&mut rotations, nj, reference);
    Ok((reference, frames, aligned, rotations))
}

/// Up to this many clips the medoid is exact: each clip's DTW cost summed over all others.
pub const MEDOID_ALL_PAIRS: usize = 300;
/// Above [`MEDOID_ALL_PAIRS`]: candidates for the medoid, drawn by a seeded permutation...
pub const MEDOID_CANDIDATES: usize = 64;
/// ... each scored by its summed DTW cost to this many other clips of the same permutation.
pub const MEDOID_SAMPLE: usize = 512;

/// The medoid under DTW cost (pairwise, in parallel), or the clip closest to the mean length.
/// Past [`MEDOID_ALL_PAIRS`] clips the medoid is taken among [`MEDOID_CANDIDATES`] seeded
/// candidates scored against [`MEDOID_SAMPLE`] seeded others, so the cost per primitive stays
/// bounded (all pairs would grow as N²) and the choice is reproducible.
fn choose_reference(
    clips: &[Clip],
    positions: &[Vec<DVec3>],
    nj: usize,
    choice: ReferenceChoice,
    progress: &dyn Progress,
) -> Result<usize, DatabaseError> {
    let n = clips.len();
    match choice {
        ReferenceChoice::MeanLength => {
            let mean = clips.iter().map(|c| c.num_frames() as f64).sum::<f64>() / n as f64;
            Ok((0..n)
                .min_by(|&a, &b| {
                    let da = (clips[a].num_frames() as f64 - mean).abs();
                    let db = (clips[b].num_frames() as f64 - mean).abs();
                    da.total_cmp(&db)
                })
                .unwrap_or(0))
        }
        ReferenceChoice::Medoid => {
            let (candidates, others): (Vec<usize>, Vec<usize>) = if n <= MEDOID_ALL_PAIRS {
                ((0..n).collect(), (0..n).collect())
            } else {
                use rand::SeedableRng;
                use rand::seq::SliceRandom;
                let mut order: Vec<usize> = (0..n).collect();
                order.shuffle(&mut rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0));
                let cands = order[..MEDOID_CANDIDATES].to_vec();
                let rest = order[MEDOID_CANDIDATES..(MEDOID_CANDIDATES + MEDOID_SAMPLE).min(n)]
                    .iter()
                    .chain(&cands)
                    .copied()
                    .collect();
                (cands, rest)
            };
            // The lowest complete sum so far (non-negative f64 bits order like the values): a
            // candidate whose partial sum passes it cannot be the medoid and stops early. It
            // only drops candidates that lose, so the choice is the exact medoid's.
            let best = std::sync::atomic::AtomicU64::new(f64::INFINITY.to_bits());
            let costs: Vec<f64> = candidates
                .par_iter()
                .map(|&a| {
                    let mut sum = 0.0;
                    for &b in others.iter().filter(|&&b| b != a) {
                        if progress.is_cancelled() {
                            return f64::INFINITY;
                        }
                        sum += align(&positions[a], &positions[b], nj).cost;
                        if sum > f64::from_bits(best.load(Ordering::Relaxed)) {
                            return f64::INFINITY;
                        }
                    }
                    best.fetch_min(sum.to_bits(), Ordering::Relaxed);
                    sum
                })
                .collect();
            if progress.is_cancelled() {
                return Err(DatabaseError::Cancelled);
            }
            Ok((0..candidates.len())
                .min_by(|&a, &b| costs[a].total_cmp(&costs[b]))
                .map(|i| candidates[i])
                .unwrap_or(0))
        }
    }
}
