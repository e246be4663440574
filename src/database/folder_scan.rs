//! Scanning a folder: every BVH file read (in parallel) far enough to sort it into a skeleton
//! group or list it as not used, and the groups named by the rule in `folder.rs`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::{DatabaseError, Progress, Rule};
use crate::bvh::Bvh;
use crate::motion::{MotionError, NameMap, Side, Take, Units, find_foot};

/// How a folder is opened.
#[derive(Clone, Debug, PartialEq)]
pub struct FolderParams {
    /// `Whole` (each file one clip) or `Steps` (stance steps by side and direction).
    pub rule: Rule,
    /// Joint-name table applied before the built-in families.
    pub joint_names: BTreeMap<String, String>,
    /// Cache folder of the prepared groups (`None`: no cache).
    pub cache_dir: Option<PathBuf>,
}

impl Default for FolderParams {
    fn default() -> FolderParams {
        FolderParams {
            rule: Rule::Whole,
            joint_names: BTreeMap::new(),
            cache_dir: None,
        }
    }
}

/// Files that share one skeleton.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SkeletonGroup {
    pub name: String,
    /// Root joint name (after re-rooting a static root above a moving hip).
    pub root: String,
    pub joints: usize,
    /// The group's units (its first file's); other files are converted to them.
    pub units: Units,
    /// The naming family recognized in the first file (`bandai`, `cmu-asf`, …).
    pub family: String,
    pub files: Vec<PathBuf>,
    /// Each file's own frame rate.
    pub file_fps: Vec<f64>,
    /// The rate every take of the group is resampled to: the most common among its files.
    pub fps: f64,
}

/// A file that is in no group, and why.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct UnplacedFile {
    pub file: PathBuf,
    pub reason: String,
}

/// The files of a folder sorted into skeleton groups.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct FolderScan {
    /// The folder group names are relative to (the opened folder, or the files' common one).
    pub root: PathBuf,
    pub groups: Vec<SkeletonGroup>,
    pub unplaced: Vec<UnplacedFile>,
}

/// Fewest frames a whole file needs to be a clip (a cubic B-spline fit).
const MIN_FRAMES: usize = 4;

/// The BVH files of a list of files and folders (folders searched recursively), sorted.
pub fn bvh_files(paths: &[PathBuf]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            out.extend(crate::fsio::find_bvh_files(p));
        } else {
            out.push(p.clone());
        }
    }
    out.sort();
    out.dedup();
    out
}

/// The deepest folder holding every path (folders count as themselves).
fn common_folder(paths: &[PathBuf]) -> PathBuf {
    let dirs: Vec<PathBuf> = paths
        .iter()
        .map(|p| {
            let abs = std::fs::canonicalize(p).unwrap_or_else(|_| p.clone());
            if abs.is_dir() {
                abs
            } else {
                abs.parent().map(Path::to_path_buf).unwrap_or_default()
            }
        })
        .collect();
    let Some(first) = dirs.first() else {
        return PathBuf::new();
    };
    let mut common: Vec<_> = first.components().collect();
    for d in &dirs[1..] {
        let n = common
            .iter()
            .zip(d.components())
            .take_while(|(a, b)| **a == *b)
            .count();
        common.truncate(n);
    }
    common.iter().collect()
}

/// A skeleton's grouping key: canonical names and parents.
type Key = Vec<(String, Option<usize>)>;

/// What the scan learns from one file.
struct Scanned {
    key: Key,
    root: String,
    units: Units,
    family: &'static str,
    feet: bool,
    frames: usize,
    fps: f64,
}

/// Why a file is left out of the scan.
#[derive(Debug, thiserror::Error)]
enum ScanError {
    #[error(transparent)]
    Bvh(#[from] crate::bvh::BvhError),
    #[error("{}: {source}", path.display())]
    Motion { path: PathBuf, source: MotionError },
    #[error("cancelled")]
    Cancelled,
}

/// Reads one file far enough to group it: its skeleton's key, units, name family, feet, length.
fn scan_one(path: &Path, names: &NameMap) -> Result<Scanned, ScanError> {
    let bvh = Bvh::from_path(path)?;
    let mut take = Take::from_bvh(&bvh).map_err(|source| ScanError::Motion {
        path: path.to_path_buf(),
        source,
    })?;
    if let Some(promoted) = take.promote_moving_child_root() {
        take = promoted;
    }
    let sk = &take.skeleton;
    let canonical = names.skeleton_names(sk);
    let raw: Vec<&str> = sk.joints.iter().map(|j| j.name.as_str()).collect();
    Ok(Scanned {
        key: canonical
            .into_iter()
            .zip(sk.joints.iter().map(|j| j.parent))
            .collect(),
        root: sk.joints[0].name.clone(),
        units: sk.units,
        family: crate::motion::NameFamily::detect(&raw).name(),
        feet: find_foot(sk, Side::Left).is_some() && find_foot(sk, Side::Right).is_some(),
        frames: take.num_frames(),
        fps: take.fps(),
    })
}

/// A name without `/` or other characters that do not belong in a primitive or file name.
fn sanitize(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_alphanumeric() || c == '-' || c == '_' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Sorts files into skeleton groups; reads every file (in parallel).
pub fn scan_files(
    paths: &[PathBuf],
    params: &FolderParams,
    progress: &dyn Progress,
) -> Result<FolderScan, DatabaseError> {
    let files = bvh_files(paths);
    let root = common_folder(paths);
    let names = NameMap::new(params.joint_names.clone());
    let done = std::sync::atomic::AtomicUsize::new(0);
    progress.report("reading files", 0, files.len());
    let scanned: Vec<Result<Scanned, ScanError>> = files
        .par_iter()
        .map(|f| {
            if progress.is_cancelled() {
                return Err(ScanError::Cancelled);
            }
            let r = scan_one(f, &names);
            let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress.report("reading files", d, files.len());
            r
        })
        .collect();
    if progress.is_cancelled() {
        return Err(DatabaseError::Cancelled);
    }
    let mut scan = FolderScan {
        root: root.clone(),
        ..FolderScan::default()
    };
    let mut keys: Vec<Key> = Vec::new();
    for (file, s) in files.into_iter().zip(scanned) {
        let s = match s {
            Ok(s) => s,
            Err(reason) => {
                let reason = reason.to_string();
                scan.unplaced.push(UnplacedFile { file, reason });
                continue;
            }
        };
        if params.rule == Rule::Whole && s.frames < MIN_FRAMES {
            let reason = format!(
                "{} frame(s): a clip needs at least {MIN_FRAMES} for a cubic B-spline fit",
                s.frames
            );
            scan.unplaced.push(UnplacedFile { file, reason });
            continue;
        }
        if params.rule == Rule::Steps && !s.feet {
            let reason = "no left and right foot joints found by name (LeftFoot, Foot_L, \
                          L_Ankle, …): the steps rule needs both"
                .to_string();
            scan.unplaced.push(UnplacedFile { file, reason });
            continue;
        }
        let Some(g) = keys.iter().position(|k| *k == s.key) else {
            keys.push(s.key);
            scan.groups.push(SkeletonGroup {
                name: String::new(),
                root: s.root,
                joints: keys.last().map_or(0, Vec::len),
                units: s.units,
                family: s.family.to_string(),
                files: vec![file],
                file_fps: vec![s.fps],
                fps: s.fps,
            });
            continue;
        };
        let group = &mut scan.groups[g];
        if s.units != group.units
            && (s.units.cm_per_unit().is_none() || group.units.cm_per_unit().is_none())
        {
            let reason = format!(
                "the skeleton of group {} but units {} where the group's are {}: cannot convert \
                 (set `units` in a database description)",
                g + 1,
                s.units.short_name(),
                group.units.short_name()
            );
            scan.unplaced.push(UnplacedFile { file, reason });
            continue;
        }
        group.files.push(file);
        group.file_fps.push(s.fps);
    }
    for g in &mut scan.groups {
        g.fps = most_common_rate(&g.file_fps);
    }
    name_groups(&mut scan.groups, &root);
    Ok(scan)
}

/// The most common of some frame rates (rates within 0.01 fps are one; ties go to the higher).
fn most_common_rate(rates: &[f64]) -> f64 {
    let key = |r: f64| (r * 100.0).round() as i64;
    rates
        .iter()
        .copied()
        .max_by(|a, b| {
            let count = |r: f64| rates.iter().filter(|x| key(**x) == key(r)).count();
            count(*a).cmp(&count(*b)).then(key(*a).cmp(&key(*b)))
        })
        .unwrap_or(30.0)
}

/// Names the groups by the stable rule of `folder.rs`'s module documentation.
fn name_groups(groups: &mut [SkeletonGroup], root: &Path) {
    let folder_names: Vec<Option<String>> = groups
        .iter()
        .map(|g| {
            let common = common_folder(&g.files);
            let rel = common.strip_prefix(root).ok()?;
            let parts: Vec<String> = rel
                .components()
                .map(|c| sanitize(&c.as_os_str().to_string_lossy()))
                .collect();
            (!parts.is_empty()).then(|| parts.join("-"))
        })
        .collect();
    let mut taken: Vec<String> = Vec::new();
    for (i, g) in groups.iter_mut().enumerate() {
        let unique_folder = folder_names[i].as_ref().filter(|f| {
            folder_names
                .iter()
                .filter(|o| o.as_ref() == Some(*f))
                .count()
                == 1
        });
        let base = match unique_folder {
            Some(f) => f.clone(),
            None => format!("{}-{}", sanitize(&g.root), g.joints),
        };
        let mut name = base.clone();
        let mut n = 2;
        while taken.contains(&name) {
            name = format!("{base}-{n}");
            n += 1;
        }
        taken.push(name.clone());
        g.name = name;
    }
}
