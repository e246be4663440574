//! Folders (or lists) of BVH files as a database: the files are grouped by skeleton (same
//! topology and canonical joint names, see [`NameMap`]), each group gets its own primitives,
//! and every file is either in a group or listed with the reason it is not.
//!
//! Group names follow one stable rule: the files' common folder below the opened folder
//! (`bandai-namco`, `cmu-iclone`), else — when that is the opened folder itself or another
//! group has the same folder — the root joint and joint count (`Hips-31`). With several
//! groups, primitives are named `<group>-<primitive>` (`bandai-namco-walk_leftStance`); a
//! single group keeps the plain names (`clips`, `walk_leftStance`). Reading the files and naming
//! the groups: `folder_scan.rs`.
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

use super::folder_scan::{FolderParams, FolderScan, UnplacedFile, scan_files};
use super::{DatabaseConfig, DatabaseError, PreparedDatabase, Progress, Rule, load_or_build};
use crate::motion::{Side, StepDirection, StepKind};

/// Above this many files per group, the `whole` rule takes the clip of mean length as the
/// reference instead of the DTW medoid (which costs all pairs of clips).
const MEDOID_MAX_FILES: usize = 24;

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
