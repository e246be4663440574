//! The database description file (TOML).

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::DatabaseError;
use crate::motion::{Side, StepDirection, StepKind, StepParams};

/// How a primitive's files are cut into clips.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Rule {
    /// Each file is one clip.
    Whole,
    /// Frame ranges from a CSV `file,primitive,start,end` or the authors' annotation format.
    Segments,
    /// Automatic stance steps (see [`crate::motion::segment_steps`]).
    Steps,
}

/// The clip every other clip is aligned to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ReferenceChoice {
    /// The clip with the least summed DTW cost to all others.
    #[default]
    Medoid,
    /// The clip whose length is closest to the mean length (the authors' choice).
    MeanLength,
}

/// `basis = 12` or `basis = "auto"` (the knee of joint-space RMSE vs K).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum BasisSetting {
    #[default]
    Auto,
    Fixed(usize),
}

/// Written as it is read: a number, or `"auto"`.
impl serde::Serialize for BasisSetting {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            BasisSetting::Auto => s.serialize_str("auto"),
            BasisSetting::Fixed(k) => s.serialize_u64(*k as u64),
        }
    }
}

impl<'de> Deserialize<'de> for BasisSetting {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Number(i64),
            Text(String),
        }
        match Raw::deserialize(d)? {
            Raw::Number(n) if n >= 4 => Ok(BasisSetting::Fixed(n as usize)),
            Raw::Number(n) => Err(serde::de::Error::custom(format!(
                "basis = {n}: a cubic B-spline needs at least 4 basis functions"
            ))),
            Raw::Text(t) if t == "auto" => Ok(BasisSetting::Auto),
            Raw::Text(t) => Err(serde::de::Error::custom(format!(
                "basis = \"{t}\": expected a number ≥ 4 or \"auto\""
            ))),
        }
    }
}

fn default_kinds() -> Vec<StepKind> {
    vec![StepKind::Cycle]
}

fn default_directions() -> Vec<StepDirection> {
    StepDirection::ALL.to_vec()
}

fn default_max_basis() -> usize {
    40
}

/// One `[[primitive]]` table.
#[derive(Clone, Debug, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct PrimitiveConfig {
    pub name: String,
    /// Glob patterns relative to the TOML file (rules `whole` and `steps`).
    #[serde(default)]
    pub files: Vec<String>,
    pub rule: Rule,
    /// `steps`: which stance foot.
    pub side: Option<Side>,
    /// `steps`: which step kinds (default `["cycle"]`).
    #[serde(default = "default_kinds")]
    pub kinds: Vec<StepKind>,
    /// `steps`: which travel directions (forward / backward / left / right; default all).
    #[serde(default = "default_directions")]
    pub directions: Vec<StepDirection>,
    /// `steps`: detector thresholds.
    #[serde(default)]
    pub steps: StepParams,
    /// `segments`: a CSV `file,primitive,start,end` (files relative to the CSV).
    pub segments: Option<String>,
    /// `segments`: the authors' format (a `.bvh` line, then `action primitive start end` lines).
    pub annotations: Option<String>,
    /// `segments`: the label to take (default: this primitive's name).
    pub select: Option<String>,
    #[serde(default)]
    pub basis: BasisSetting,
    /// Largest K tried by `basis = "auto"`.
    #[serde(default = "default_max_basis")]
    pub max_basis: usize,
    #[serde(default)]
    pub reference: ReferenceChoice,
    /// Override of the detected units (m, cm, mm, in, cmu).
    pub units: Option<String>,
    /// Override of the detected up axis (x, y, z).
    pub up: Option<String>,
    /// When no file gives a clip (no step of the asked side and direction), leave the
    /// primitive out of the database instead of failing the build.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub optional: bool,
    /// Also cut each take's left–right mirror image ([`crate::motion::mirrored`]): its clips
    /// are named `…~mirror`, and a scarce kind of step then counts for both stance sides.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub mirror: bool,
    /// The frame rate this primitive's takes are resampled to (default: the database's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fps: Option<f64>,
}

/// A parsed database description, with the folder its paths are relative to.
#[derive(Clone, Debug, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct DatabaseConfig {
    pub name: Option<String>,
    /// Joint-name mapping applied before the built-in families (exact name → canonical name),
    /// so captures with the same topology but other names share a primitive:
    /// `[joint_names]` then `"pelvis" = "Hips"` lines.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub joint_names: std::collections::BTreeMap<String, String>,
    /// The frame rate every take is resampled to before cutting (default: the most common
    /// rate among the database's files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fps: Option<f64>,
    #[serde(rename = "primitive", default)]
    pub primitives: Vec<PrimitiveConfig>,
    #[serde(skip)]
    pub base_dir: PathBuf,
    #[serde(skip)]
    pub path: PathBuf,
    #[serde(skip)]
    pub text: String,
}

impl DatabaseConfig {
    /// Reads and validates a TOML file; errors name the file, line and column.
    pub fn from_path(path: &Path) -> Result<DatabaseConfig, DatabaseError> {
        let text = std::fs::read_to_string(path).map_err(|source| DatabaseError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut config = Self::from_str(&text, path)?;
        config.path = path.to_path_buf();
        config.base_dir = path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        Ok(config)
    }

    /// Parses TOML text; `path` is used in messages only.
    pub fn from_str(text: &str, path: &Path) -> Result<DatabaseConfig, DatabaseError> {
        let mut config: DatabaseConfig =
            toml::from_str(text).map_err(|e| DatabaseError::Config {
                path: path.to_path_buf(),
                message: e.to_string().trim_end().to_string(),
            })?;
        config.text = text.to_string();
        let err = |message: String| DatabaseError::Config {
            path: path.to_path_buf(),
            message,
        };
        if config.primitives.is_empty() {
            return Err(err("no [[primitive]] tables".into()));
        }
        if let Some(fps) = config.fps
            && !(fps.is_finite() && fps > 0.0)
        {
            return Err(err(format!(
                "fps = {fps}: expected a positive number of frames per second"
            )));
        }
        for (i, p) in config.primitives.iter().enumerate() {
            if let Some(fps) = p.fps
                && !(fps.is_finite() && fps > 0.0)
            {
                return Err(err(format!(
                    "primitive `{}`: fps = {fps}: expected a positive number of frames per second",
                    p.name
                )));
            }
            if config.primitives[..i].iter().any(|q| q.name == p.name) {
                return Err(err(format!("primitive `{}` is defined twice", p.name)));
            }
            match p.rule {
                Rule::Steps
                    if p.side.is_none() && p.kinds.iter().any(|k| *k != StepKind::Stand) =>
                {
                    return Err(err(format!(
                        "primitive `{}`: rule = \"steps\" needs side = \"left\" or \"right\" \
                         (only kinds = [\"stand\"] needs none)",
                        p.name
                    )));
                }
                Rule::Steps if p.kinds.is_empty() => {
                    return Err(err(format!(
                        "primitive `{}`: kinds = []: expected some of \"start\", \"cycle\", \
                         \"end\", \"stand\"",
                        p.name
                    )));
                }
                Rule::Segments if p.segments.is_none() && p.annotations.is_none() => {
                    return Err(err(format!(
                        "primitive `{}`: rule = \"segments\" needs segments = \"FILE.csv\" or annotations = \"FILE.txt\"",
                        p.name
                    )));
                }
                Rule::Whole | Rule::Steps if p.files.is_empty() => {
                    return Err(err(format!(
                        "primitive `{}`: files = [...] is empty",
                        p.name
                    )));
                }
                _ => {}
            }
        }
        Ok(config)
    }

    /// The database's name: `name`, or the file stem.
    /// The description as TOML (what `save` writes).
    pub fn to_toml(&self) -> Result<String, toml::ser::Error> {
        toml::to_string_pretty(self)
    }

    /// After editing fields: regenerates `text`, which the cache fingerprints, so an edited
    /// description never reuses a cache of the old one.
    pub fn refresh_text(&mut self) {
        if let Ok(t) = self.to_toml() {
            self.text = t;
        }
    }

    /// A copy whose relative paths are made absolute (for saving it elsewhere).
    pub fn with_absolute_paths(&self) -> DatabaseConfig {
        let mut c = self.clone();
        let abs = |s: &String| {
            let p = Path::new(s);
            if p.is_absolute() {
                s.clone()
            } else {
                self.base_dir.join(p).display().to_string()
            }
        };
        for p in &mut c.primitives {
            p.files = p.files.iter().map(abs).collect();
            p.segments = p.segments.as_ref().map(abs);
            p.annotations = p.annotations.as_ref().map(abs);
        }
        c.refresh_text();
        c
    }

    pub fn display_name(&self) -> String {
        self.name.clone().unwrap_or_else(|| {
            self.path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "database".into())
        })
    }

    /// The joint-name mapping of this database (built-in families plus `[joint_names]`).
    pub fn name_map(&self) -> crate::motion::NameMap {
        crate::motion::NameMap::new(self.joint_names.clone())
    }

    pub fn primitive(&self, name: &str) -> Option<&PrimitiveConfig> {
        self.primitives.iter().find(|p| p.name == name)
    }

    /// Every BVH file the database reads (and the annotation files of `segments` primitives),
    /// sorted, deduplicated.
    pub fn source_files(&self) -> Result<Vec<PathBuf>, DatabaseError> {
        let mut files: Vec<PathBuf> = Vec::new();
        for p in &self.primitives {
            if p.rule == Rule::Segments {
                for f in p.segments.iter().chain(&p.annotations) {
                    files.push(relative(&self.base_dir, f));
                }
                // The annotated BVH files are listed inside.
                for s in p
                    .segments
                    .iter()
                    .map(|f| super::read_segments_csv(&relative(&self.base_dir, f)))
                    .chain(
                        p.annotations
                            .iter()
                            .map(|f| super::read_annotations(&relative(&self.base_dir, f))),
                    )
                {
                    files.extend(s?.into_iter().map(|s| s.file));
                }
            } else {
                files.extend(self.resolve_files(p)?);
            }
        }
        files.sort();
        files.dedup();
        Ok(files)
    }

    /// The rate every take is resampled to: `fps`, else the most common rate among the
    /// database's BVH files (read from their headers; ties go to the higher rate).
    pub fn target_fps(&self) -> Result<Option<f64>, DatabaseError> {
        if self.fps.is_some() {
            return Ok(self.fps);
        }
        let mut votes: Vec<(i64, usize, f64)> = Vec::new();
        for f in self.source_files()? {
            let Some(t) = crate::bvh::Bvh::frame_time_in_header(&f) else {
                continue;
            };
            // Rates within 0.01 fps are one rate.
            let key = (100.0 / t).round() as i64;
            match votes.iter_mut().find(|v| v.0 == key) {
                Some(v) => v.1 += 1,
                None => votes.push((key, 1, 1.0 / t)),
            }
        }
        Ok(votes
            .iter()
            .max_by(|a, b| a.1.cmp(&b.1).then(a.0.cmp(&b.0)))
            .map(|v| v.2))
    }

    /// Expands a primitive's glob patterns (sorted, deduplicated).
    pub fn resolve_files(&self, p: &PrimitiveConfig) -> Result<Vec<PathBuf>, DatabaseError> {
        let mut out = Vec::new();
        for pattern in &p.files {
            let full = self.base_dir.join(pattern);
            let text = full.to_string_lossy().into_owned();
            let paths = glob::glob(&text).map_err(|e| DatabaseError::Config {
                path: self.path.clone(),
                message: format!("primitive `{}`: bad pattern `{pattern}`: {e}", p.name),
            })?;
            let before = out.len();
            out.extend(paths.filter_map(Result::ok));
            if out.len() == before {
                return Err(DatabaseError::Config {
                    path: self.path.clone(),
                    message: format!(
                        "primitive `{}`: `{pattern}` matches no file (looked for {text})",
                        p.name
                    ),
                });
            }
        }
        out.sort();
        out.dedup();
        Ok(out)
    }
}

/// Resolves a path relative to the database file.
pub(super) fn relative(base: &Path, p: &str) -> PathBuf {
    base.join(p)
}

/// Side of a step rule (for messages).
pub(super) fn side_name(side: Option<Side>) -> &'static str {
    side.map_or("?", Side::name)
}
