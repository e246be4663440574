//! Folders (or lists) of BVH files as a database: the files are grouped by skeleton (same
//! topology and canonical joint names, see [`NameMap`]), each group gets its own primitives,
//! and every file is either in a group or listed with the reason it is not.
//!
//! Group names follow one stable rule: the files' common folder below the opened folder
//! (`bandai-namco`, `cmu-iclone`), else — when that is the opened folder itself or another
//! group has the same folder — the root joint and joint count (`Hips-31`). With several
//! groups, primitives are named `<group>-<primitive>` (`bandai-namco-walk_leftStance`); a
//! single group keeps the plain names (`clips`, `walk_leftStance`).
//!
//! ```no_run
//! use motion_atlas::database::{FolderParams, NoProgress, Rule, build_folder};
//! let folder = build_folder(
//!     &["../shared/mocap".into()],
//!     &FolderParams { rule: Rule::Whole, ..FolderParams::default() },
//!     &NoProgress,
//! )
//! .unwrap();
//! for g in &folder.report.scan.groups {
//!     println!("{}: {} files, {} joints", g.name, g.files.len(), g.joints);
//! }
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::{DatabaseConfig, DatabaseError, PreparedDatabase, Progress, Rule, load_or_build};
use crate::bvh::Bvh;
use crate::motion::{MotionError, NameMap, Side, StepDirection, StepKind, Take, Units, find_foot};

/// Fewest frames a whole file needs to be a clip (a cubic B-spline fit).
const MIN_FRAMES: usize = 4;
/// Above this many files per group, the `whole` rule takes the clip of mean length as the
/// reference instead of the DTW medoid (which costs all pairs of clips).
const MEDOID_MAX_FILES: usize = 24;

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

/// What a folder build found: the scan (groups that failed to build moved to `unplaced`),
/// which group each primitive belongs to, and how many clips each file gave.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct FolderReport {
    pub scan: FolderScan,
    /// Per group (same order as `scan.groups`): the primitives it asked for that found no clip.
    pub empty_primitives: Vec<Vec<String>>,
    /// Per primitive of the database: the index of its group in `scan.groups`.
    pub primitive_groups: Vec<usize>,
    /// Per group, per file: the clips it gave (over the group's primitives).
    pub file_clips: Vec<Vec<usize>>,
}

impl FolderReport {
    /// The primitives of one group, as indices into the database's primitives.
    pub fn group_primitives(&self, group: usize) -> Vec<usize> {
        (0..self.primitive_groups.len())
            .filter(|&p| self.primitive_groups[p] == group)
            .collect()
    }
}

/// A built folder: what was found, the description of all primitives, the prepared data.
pub struct FolderDatabase {
    pub report: FolderReport,
    pub config: DatabaseConfig,
    pub db: PreparedDatabase,
}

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

/// Names the groups by the stable rule of the module documentation.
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

/// How a folder's primitive is cut from its group's files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum FolderCut {
    Whole,
    Steps(Side, StepDirection, StepKind),
    Stand,
}

/// The primitives a rule asks of a group: for steps, every kind of step (cycle, start, end) of
/// each direction and stance side (`walk_leftStance`, `walkStart_leftStance`,
/// `sidestepLeftEnd_rightStance`, …) and `stand`, all optional; else one of whole clips.
fn primitive_names(rule: Rule) -> Vec<(String, FolderCut)> {
    match rule {
        Rule::Steps => {
            let mut out = Vec::new();
            for (direction, stem) in [
                (StepDirection::Forward, "walk"),
                (StepDirection::Backward, "walkBack"),
                (StepDirection::Left, "sidestepLeft"),
                (StepDirection::Right, "sidestepRight"),
            ] {
                for kind in [StepKind::Cycle, StepKind::Start, StepKind::End] {
                    for side in [Side::Left, Side::Right] {
                        out.push((
                            format!("{stem}{}_{}Stance", kind.name_suffix(), side.name()),
                            FolderCut::Steps(side, direction, kind),
                        ));
                    }
                }
            }
            out.push(("stand".to_string(), FolderCut::Stand));
            out
        }
        _ => vec![("clips".to_string(), FolderCut::Whole)],
    }
}

impl FolderScan {
    /// The name a group gives its primitives: `<group>-` with several groups, else none.
    pub fn prefix(&self, group: usize) -> String {
        if self.groups.len() > 1 {
            format!("{}-", self.groups[group].name)
        } else {
            String::new()
        }
    }

    /// The database description of one group (its files, absolute, escaped as glob patterns).
    pub fn group_config(&self, group: usize, params: &FolderParams) -> DatabaseConfig {
        let g = &self.groups[group];
        let files: Vec<String> = g
            .files
            .iter()
            .map(|f| {
                let abs = std::fs::canonicalize(f).unwrap_or_else(|_| f.clone());
                glob::Pattern::escape(&abs.to_string_lossy())
            })
            .collect();
        let prefix = self.prefix(group);
        let mut text = format!("name = {:?}\n", g.name);
        if !params.joint_names.is_empty() {
            text.push_str("\n[joint_names]\n");
            for (k, v) in &params.joint_names {
                text.push_str(&format!("{k:?} = {v:?}\n"));
            }
        }
        let files = files
            .iter()
            .map(|f| format!("{f:?}"))
            .collect::<Vec<_>>()
            .join(", ");
        for (name, steps) in primitive_names(params.rule) {
            text.push_str(&format!(
                "\n[[primitive]]\nname = {:?}\nfiles = [{files}]\nfps = {:?}\n",
                format!("{prefix}{name}"),
                g.fps
            ));
            match steps {
                FolderCut::Steps(side, direction, kind) => {
                    let direction = serde_json::to_string(&direction).unwrap_or_default();
                    let kind = serde_json::to_string(&kind).unwrap_or_default();
                    text.push_str(&format!(
                        "rule = \"steps\"\nside = \"{}\"\ndirections = [{direction}]\n\
                         kinds = [{kind}]\noptional = true\n",
                        side.name()
                    ));
                }
                FolderCut::Stand => {
                    text.push_str("rule = \"steps\"\nkinds = [\"stand\"]\noptional = true\n");
                }
                FolderCut::Whole => {
                    text.push_str("rule = \"whole\"\n");
                    if g.files.len() > MEDOID_MAX_FILES {
                        text.push_str("reference = \"mean-length\"\n");
                    }
                }
            }
        }
        let virtual_path = self.root.join(format!("{}.toml", g.name));
        let mut config = DatabaseConfig::from_str(&text, &virtual_path)
            .expect("a generated description is valid");
        config.path = virtual_path;
        config.base_dir = self.root.clone();
        config
    }
}

/// Scans files and folders, then builds (or loads from the cache) each group's primitives.
/// A group whose build fails moves its files to `unplaced` with the error as the reason;
/// only cancellation, and a folder where nothing builds, are errors.
pub fn build_folder(
    paths: &[PathBuf],
    params: &FolderParams,
    progress: &dyn Progress,
) -> Result<FolderDatabase, DatabaseError> {
    if !matches!(params.rule, Rule::Whole | Rule::Steps) {
        return Err(DatabaseError::Config {
            path: paths.first().cloned().unwrap_or_default(),
            message: "a folder is cut by the `whole` or the `steps` rule".into(),
        });
    }
    let mut scan = scan_files(paths, params, progress)?;
    let mut kept = Vec::new();
    let mut empty_primitives = Vec::new();
    let mut primitive_groups = Vec::new();
    let mut primitives = Vec::new();
    let mut configs = Vec::new();
    for g in 0..scan.groups.len() {
        let config = scan.group_config(g, params);
        match load_or_build(&config, params.cache_dir.as_deref(), progress) {
            Ok((db, _)) => {
                let built: Vec<&str> = db.primitives.iter().map(|p| p.name.as_str()).collect();
                empty_primitives.push(
                    config
                        .primitives
                        .iter()
                        .filter(|p| !built.contains(&p.name.as_str()))
                        .map(|p| p.name.clone())
                        .collect(),
                );
                primitive_groups.extend(std::iter::repeat_n(kept.len(), db.primitives.len()));
                primitives.extend(db.primitives);
                configs.push(config);
                kept.push(g);
            }
            Err(DatabaseError::Cancelled) => return Err(DatabaseError::Cancelled),
            Err(e) => {
                let reason = match e {
                    DatabaseError::Empty { .. } => format!(
                        "group {}: no stance step of any side or direction was found",
                        scan.groups[g].name
                    ),
                    e => format!("group {}: {e}", scan.groups[g].name),
                };
                scan.unplaced
                    .extend(scan.groups[g].files.iter().map(|f| UnplacedFile {
                        file: f.clone(),
                        reason: reason.clone(),
                    }));
            }
        }
    }
    let groups = std::mem::take(&mut scan.groups);
    scan.groups = groups
        .into_iter()
        .enumerate()
        .filter(|(i, _)| kept.contains(i))
        .map(|(_, g)| g)
        .collect();
    scan.unplaced.sort_by(|a, b| a.file.cmp(&b.file));
    if primitives.is_empty() {
        let first = scan.unplaced.first();
        return Err(DatabaseError::Config {
            path: scan.root.clone(),
            message: format!(
                "no file gave a clip ({} file(s) unplaced{})",
                scan.unplaced.len(),
                first.map_or(String::new(), |u| format!(
                    "; first: {}: {}",
                    u.file.display(),
                    u.reason
                ))
            ),
        });
    }
    let name = scan
        .root
        .file_name()
        .map_or("files".to_string(), |n| n.to_string_lossy().into_owned());
    let built: Vec<&str> = primitives.iter().map(|p| p.name.as_str()).collect();
    let config = merged_config(&name, &scan.root, &configs, &built, params);
    let file_clips = clips_per_file(&scan, &primitives, &primitive_groups);
    Ok(FolderDatabase {
        report: FolderReport {
            scan,
            empty_primitives,
            primitive_groups,
            file_clips,
        },
        config,
        db: PreparedDatabase { name, primitives },
    })
}

/// How many clips each file of each group gave.
fn clips_per_file(
    scan: &FolderScan,
    primitives: &[super::Primitive],
    groups: &[usize],
) -> Vec<Vec<usize>> {
    let mut counts: BTreeMap<(usize, &str), usize> = BTreeMap::new();
    for (p, &g) in primitives.iter().zip(groups) {
        for c in &p.clips {
            *counts.entry((g, c.source.as_str())).or_default() += 1;
        }
    }
    scan.groups
        .iter()
        .enumerate()
        .map(|(g, group)| {
            group
                .files
                .iter()
                .map(|f| {
                    let source = std::fs::canonicalize(f)
                        .unwrap_or_else(|_| f.clone())
                        .display()
                        .to_string();
                    counts.get(&(g, source.as_str())).copied().unwrap_or(0)
                })
                .collect()
        })
        .collect()
}

/// One description holding every built primitive of every group (what "save database"
/// writes), in the order of the prepared database.
fn merged_config(
    name: &str,
    root: &Path,
    configs: &[DatabaseConfig],
    built: &[&str],
    params: &FolderParams,
) -> DatabaseConfig {
    let mut config = configs[0].clone();
    config.name = Some(name.to_string());
    config.joint_names = params.joint_names.clone();
    config.primitives = configs
        .iter()
        .flat_map(|c| c.primitives.iter())
        .filter(|p| built.contains(&p.name.as_str()))
        .cloned()
        .collect();
    config.path = root.join(format!("{name}.toml"));
    config.base_dir = root.to_path_buf();
    config.refresh_text();
    config
}
