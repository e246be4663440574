//! A primitive's source takes: which files (and, for the `segments` rule, which annotated
//! ranges), loading each with the primitive's overrides, resampling to the database's rate, and
//! cutting it into clip ranges by the primitive's rule.

use std::path::{Path, PathBuf};

use super::DatabaseError;
use super::config::{DatabaseConfig, PrimitiveConfig, Rule, relative};
use super::segments::{Segment, read_annotations, read_segments_csv};
use crate::bvh::Bvh;
use crate::motion::{Take, Units, UpAxis, segment_steps};

/// A source file and, for the `segments` rule, its annotated ranges.
pub(super) type Source = (PathBuf, Option<Vec<Segment>>);
/// A loaded take with its clip ranges `(start, end, name)`.
pub(super) type Loaded = (PathBuf, Take, Vec<(usize, usize, String)>);

/// The source files of a primitive and, for `segments`, their ranges.
pub(super) fn sources(
    config: &DatabaseConfig,
    p: &PrimitiveConfig,
) -> Result<Vec<Source>, DatabaseError> {
    if p.rule != Rule::Segments {
        return Ok(config
            .resolve_files(p)?
            .into_iter()
            .map(|f| (f, None))
            .collect());
    }
    let mut all = Vec::new();
    if let Some(csv) = &p.segments {
        all.extend(read_segments_csv(&relative(&config.base_dir, csv))?);
    }
    if let Some(txt) = &p.annotations {
        all.extend(read_annotations(&relative(&config.base_dir, txt))?);
    }
    let label = p.select.as_deref().unwrap_or(&p.name);
    let mut out: Vec<Source> = Vec::new();
    for s in all.into_iter().filter(|s| s.label == label) {
        match out.iter_mut().find(|(f, _)| *f == s.file) {
            Some((_, Some(list))) => list.push(s),
            _ => out.push((s.file.clone(), Some(vec![s]))),
        }
    }
    if out.is_empty() {
        return Err(DatabaseError::primitive(
            &p.name,
            format!("no annotated range is labelled `{label}`"),
        ));
    }
    Ok(out)
}

/// Loads a clip's whole source take as `primitive` of `config` reads it (its overrides,
/// re-rooting), in the units of `skeleton` (the primitive's).
pub fn load_source_take(
    config: &DatabaseConfig,
    primitive: &str,
    source: &Path,
    skeleton: &crate::motion::Skeleton,
) -> Result<Take, DatabaseError> {
    let p = config
        .primitives
        .iter()
        .find(|p| p.name == primitive)
        .ok_or_else(|| DatabaseError::primitive(primitive, "not in the database description"))?;
    let mut take = load_take(source, p)?;
    take.convert_units(skeleton.units)
        .map_err(|e| DatabaseError::Motion {
            path: source.to_path_buf(),
            message: e.to_string(),
        })?;
    if take.skeleton.num_joints() != skeleton.num_joints() {
        return Err(DatabaseError::Motion {
            path: source.to_path_buf(),
            message: format!(
                "{} joints, the primitive's skeleton has {}",
                take.skeleton.num_joints(),
                skeleton.num_joints()
            ),
        });
    }
    Ok(take)
}

/// Loads a take with the primitive's overrides, re-rooted when the root is static.
pub(super) fn load_take(path: &Path, p: &PrimitiveConfig) -> Result<Take, DatabaseError> {
    let bvh = Bvh::from_path(path)?;
    let mut take = Take::from_bvh(&bvh).map_err(|e| DatabaseError::Motion {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    if let Some(promoted) = take.promote_moving_child_root() {
        take = promoted;
    }
    if let Some(u) = &p.units {
        take.skeleton.units = Units::from_short_name(u).ok_or_else(|| {
            DatabaseError::primitive(
                &p.name,
                format!("units = \"{u}\": expected m, cm, mm, in or cmu"),
            )
        })?;
    }
    if let Some(u) = &p.up {
        take.skeleton.up = UpAxis::from_name(u).ok_or_else(|| {
            DatabaseError::primitive(&p.name, format!("up = \"{u}\": expected x, y or z"))
        })?;
    }
    Ok(take)
}

/// A take resampled to the database's rate (when it has another), with its annotated frame
/// ranges moved to the new frames; durations in seconds are kept.
pub(super) fn at_rate(
    take: Take,
    fps: Option<f64>,
    segments: &Option<Vec<Segment>>,
) -> (Take, Option<Vec<Segment>>) {
    let Some(fps) = fps.filter(|f| (f - take.fps()).abs() > 1e-6 * f) else {
        return (take, segments.clone());
    };
    let ratio = fps / take.fps();
    let Ok(resampled) = take.resampled(fps) else {
        return (take, segments.clone());
    };
    let moved = segments.as_ref().map(|list| {
        list.iter()
            .map(|s| Segment {
                start: (s.start as f64 * ratio).round() as usize,
                end: (s.end as f64 * ratio).round() as usize,
                ..s.clone()
            })
            .collect()
    });
    (resampled, moved)
}

/// Cuts one take into (start, end, name) ranges.
pub(super) fn cut(
    take: &Take,
    path: &Path,
    p: &PrimitiveConfig,
    segments: &Option<Vec<Segment>>,
) -> Result<Vec<(usize, usize, String)>, DatabaseError> {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let n = take.num_frames();
    match p.rule {
        Rule::Whole => Ok(vec![(0, n, stem)]),
        Rule::Segments => {
            let mut out = Vec::new();
            for s in segments.iter().flatten() {
                if s.end > n {
                    return Err(DatabaseError::primitive(
                        &p.name,
                        format!(
                            "annotation line {}: range {}..{} is past the end of {} ({n} frames)",
                            s.line,
                            s.start,
                            s.end,
                            path.display()
                        ),
                    ));
                }
                out.push((s.start, s.end, format!("{stem}@{}-{}", s.start, s.end)));
            }
            Ok(out)
        }
        Rule::Steps => {
            let seg = segment_steps(take, &p.steps).map_err(|e| DatabaseError::Motion {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
            let mut ranges: Vec<(usize, usize)> = seg
                .steps
                .iter()
                .filter(|s| {
                    Some(s.side) == p.side
                        && p.kinds.contains(&s.kind)
                        && p.directions.contains(&s.direction)
                })
                .map(|s| (s.start, s.end))
                .collect();
            if p.kinds.contains(&crate::motion::StepKind::Stand) {
                ranges.extend(stand_clips(&seg.standing, seg.fps));
                ranges.sort_unstable();
            }
            Ok(ranges
                .into_iter()
                .map(|(s, e)| (s, e, format!("{stem}@{s}-{e}")))
                .collect())
        }
    }
}

/// Standing clips of about [`STAND_CLIP_S`]: each standing stretch cut into as many equal
/// parts as it holds whole clips (one, of its own length, when it is shorter).
fn stand_clips(standing: &[(usize, usize)], fps: f64) -> Vec<(usize, usize)> {
    let clip = (STAND_CLIP_S * fps).round().max(1.0) as usize;
    let mut out = Vec::new();
    for &(s, e) in standing {
        let parts = ((e - s) / clip).max(1);
        let len = (e - s) / parts;
        out.extend((0..parts).map(|i| (s + i * len, s + (i + 1) * len)));
    }
    out
}

/// The length of a standing clip, in seconds.
const STAND_CLIP_S: f64 = 1.0;
