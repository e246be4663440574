//! The scene file: an ordered list of `[[action]]` tables.
//!
//! ```toml
//! [[action]]
//! walk = [[0, 0], [400, 0], [400, 300]]   # ground waypoints, file units
//! [[action]]
//! reach = "reach_rightHand"               # a primitive of the folder
//! joint = "Hand_R"
//! target = [430, 150, 330]                # world position, file units
//! at = "apex"                             # or a time in seconds within the primitive
//! [[action]]
//! stand = 1.0                             # seconds
//! ```
//!
//! Errors name the file, the line and the key.

use std::ops::Range;
use std::path::{Path, PathBuf};

use glam::DVec3;
use toml::Spanned;

use super::{Action, ReachAt, Scene};
use crate::motion::UpAxis;
use crate::stats::walk::ground_point;

/// Why a scene file cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum SceneFileError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Syntax { path: PathBuf, message: String },
    #[error("{path}, line {line}: `{key}`: {message}")]
    Invalid {
        path: PathBuf,
        line: usize,
        key: String,
        message: String,
    },
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    #[serde(default)]
    action: Vec<Spanned<RawAction>>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAction {
    walk: Option<Spanned<Vec<Spanned<Vec<f64>>>>>,
    reach: Option<Spanned<String>>,
    joint: Option<Spanned<String>>,
    target: Option<Spanned<Vec<f64>>>,
    at: Option<Spanned<RawAt>>,
    stand: Option<Spanned<f64>>,
    /// The primitive a stand is taken from (default `stand`).
    primitive: Option<Spanned<String>>,
}

#[derive(serde::Deserialize)]
#[serde(untagged)]
enum RawAt {
    Seconds(f64),
    Word(String),
}

impl Scene {
    /// Reads a scene file; ground coordinates are read for a skeleton with `up` as its up axis.
    pub fn from_path(path: &Path, up: UpAxis) -> Result<Scene, SceneFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneFileError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Scene::from_str(&text, path, up)
    }

    /// Parses scene text; `path` is used in messages only.
    pub fn from_str(text: &str, path: &Path, up: UpAxis) -> Result<Scene, SceneFileError> {
        let raw: RawScene = toml::from_str(text).map_err(|e| SceneFileError::Syntax {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        if raw.action.is_empty() {
            return Err(SceneFileError::Syntax {
                path: path.to_path_buf(),
                message: "no [[action]] tables: expected `walk = [[x, z], …]`, `reach = \
                          \"PRIMITIVE\"` or `stand = SECONDS` in each"
                    .into(),
            });
        }
        let file = SceneText { text, path };
        let mut actions = Vec::new();
        for spanned in &raw.action {
            let a = spanned.get_ref();
            let kinds = [a.walk.is_some(), a.reach.is_some(), a.stand.is_some()];
            if kinds.iter().filter(|k| **k).count() != 1 {
                return Err(file.invalid(
                    spanned.span(),
                    "action",
                    "expected exactly one of `walk`, `reach` and `stand`".into(),
                ));
            }
            actions.push(if let Some(walk) = &a.walk {
                file.walk(a, walk, up)?
            } else if let Some(reach) = &a.reach {
                file.reach(a, reach)?
            } else if let Some(stand) = &a.stand {
                file.stand(a, stand)?
            } else {
                unreachable!("exactly one kind, checked above")
            });
        }
        Ok(Scene { actions })
    }
}

/// A scene file's text, for errors that name its path and the line of a key.
struct SceneText<'a> {
    text: &'a str,
    path: &'a Path,
}

impl SceneText<'_> {
    fn invalid(&self, span: Range<usize>, key: &str, message: String) -> SceneFileError {
        let start = span.start.min(self.text.len());
        SceneFileError::Invalid {
            path: self.path.to_path_buf(),
            line: self.text[..start].matches('\n').count() + 1,
            key: key.to_string(),
            message,
        }
    }

    /// An error at the first key of a reach (`joint`, `target`, `at`) in another action.
    fn no_reach_keys(&self, a: &RawAction) -> Result<(), SceneFileError> {
        let reach_keys = [
            ("joint", a.joint.as_ref().map(Spanned::span)),
            ("target", a.target.as_ref().map(Spanned::span)),
            ("at", a.at.as_ref().map(Spanned::span)),
        ];
        match reach_keys.into_iter().find_map(|(k, at)| Some((k, at?))) {
            Some((key, at)) => {
                Err(self.invalid(at, key, format!("`{key}` belongs to a reach action")))
            }
            None => Ok(()),
        }
    }

    /// `walk = [[x, z], …]`: ground coordinates along the skeleton's ground axes.
    fn walk(
        &self,
        a: &RawAction,
        walk: &Spanned<Vec<Spanned<Vec<f64>>>>,
        up: UpAxis,
    ) -> Result<Action, SceneFileError> {
        self.no_reach_keys(a)?;
        if let Some(primitive) = &a.primitive {
            return Err(self.invalid(
                primitive.span(),
                "primitive",
                "a walk takes its steps from the folder's step models".into(),
            ));
        }
        let axes = up.ground_indices().map(|i| ["x", "y", "z"][i]).join(", ");
        let mut waypoints = Vec::new();
        for (i, w) in walk.get_ref().iter().enumerate() {
            match w.get_ref()[..] {
                [a, b] if a.is_finite() && b.is_finite() => waypoints.push(ground_point(up, a, b)),
                _ => {
                    return Err(self.invalid(
                        w.span(),
                        "walk",
                        format!("waypoint {}: expected [{axes}] (two numbers)", i + 1),
                    ));
                }
            }
        }
        if waypoints.is_empty() {
            return Err(self.invalid(
                walk.span(),
                "walk",
                "expected at least one waypoint ([[x, z], …])".into(),
            ));
        }
        Ok(Action::Walk { waypoints })
    }

    /// `reach = "PRIMITIVE"` with `joint`, `target` and (optionally) `at`.
    fn reach(&self, a: &RawAction, reach: &Spanned<String>) -> Result<Action, SceneFileError> {
        let joint = a.joint.as_ref().ok_or_else(|| {
            self.invalid(
                reach.span(),
                "joint",
                "a reach needs `joint = \"NAME\"` (the joint put at the target)".into(),
            )
        })?;
        let target = a.target.as_ref().ok_or_else(|| {
            self.invalid(
                reach.span(),
                "target",
                "a reach needs `target = [x, y, z]` (world position, file units)".into(),
            )
        })?;
        let t = target.get_ref();
        if t.len() != 3 || t.iter().any(|v| !v.is_finite()) {
            return Err(self.invalid(
                target.span(),
                "target",
                "expected [x, y, z] (three numbers)".into(),
            ));
        }
        let at = match a.at.as_ref().map(|a| (a.span(), a.get_ref())) {
            None => ReachAt::Apex,
            Some((_, RawAt::Word(w))) if w == "apex" => ReachAt::Apex,
            Some((_, RawAt::Seconds(s))) if s.is_finite() && *s >= 0.0 => ReachAt::Seconds(*s),
            Some((span, _)) => {
                return Err(self.invalid(
                    span,
                    "at",
                    "expected \"apex\" or a time in seconds ≥ 0".into(),
                ));
            }
        };
        if let Some(primitive) = &a.primitive {
            return Err(self.invalid(
                primitive.span(),
                "primitive",
                "a reach names its primitive in `reach`".into(),
            ));
        }
        Ok(Action::Reach {
            primitive: reach.get_ref().clone(),
            joint: joint.get_ref().clone(),
            target: DVec3::new(t[0], t[1], t[2]),
            at,
        })
    }

    /// `stand = SECONDS`, optionally with the `primitive` it is taken from.
    fn stand(&self, a: &RawAction, stand: &Spanned<f64>) -> Result<Action, SceneFileError> {
        self.no_reach_keys(a)?;
        let seconds = *stand.get_ref();
        if !(seconds.is_finite() && seconds > 0.0) {
            return Err(self.invalid(
                stand.span(),
                "stand",
                format!("expected a time in seconds > 0, got {seconds}"),
            ));
        }
        Ok(Action::Stand {
            seconds,
            primitive: a.primitive.as_ref().map(|p| p.get_ref().clone()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Scene, SceneFileError> {
        Scene::from_str(text, Path::new("scene.toml"), UpAxis::Y)
    }

    #[test]
    fn the_example_scene_reads() {
        let scene = parse(
            "[[action]]\nwalk = [[0, 0], [400, 0], [400, 300]]\n[[action]]\n\
             reach = \"reach_rightHand\"\njoint = \"Hand_R\"\ntarget = [430, 150, 330]\n\
             at = \"apex\"\n[[action]]\nstand = 1.0\n[[action]]\nreach = \"r\"\njoint = \"J\"\n\
             target = [1, 2, 3]\nat = 0.5\n",
        )
        .unwrap();
        assert_eq!(scene.actions.len(), 4);
        assert_eq!(
            scene.actions[0],
            Action::Walk {
                waypoints: vec![
                    DVec3::ZERO,
                    DVec3::new(400.0, 0.0, 0.0),
                    DVec3::new(400.0, 0.0, 300.0)
                ]
            }
        );
        assert!(
            matches!(&scene.actions[1], Action::Reach { at: ReachAt::Apex, joint, .. } if joint == "Hand_R")
        );
        assert_eq!(
            scene.actions[2],
            Action::Stand {
                seconds: 1.0,
                primitive: None
            }
        );
        assert!(matches!(
            scene.actions[3],
            Action::Reach {
                at: ReachAt::Seconds(0.5),
                ..
            }
        ));
    }

    #[test]
    fn errors_name_the_line_and_the_key() {
        let cases = [
            (
                "[[action]]\nwalk = [[0, 0]]\n[[action]]\nreach = \"r\"\ntarget = [1, 2, 3]\n",
                "line 4: `joint`",
            ),
            (
                "[[action]]\nstand = 1.0\n[[action]]\nreach = \"r\"\njoint = \"J\"\ntarget = [1, 2]\n",
                "line 6: `target`",
            ),
            (
                "[[action]]\nwalk = [[0, 0], [1, 2, 3]]\n",
                "line 2: `walk`: waypoint 2",
            ),
            ("[[action]]\nstand = -1\n", "line 2: `stand`"),
            (
                "[[action]]\nreach = \"r\"\njoint = \"J\"\ntarget = [1, 2, 3]\nat = \"end\"\n",
                "line 5: `at`",
            ),
            ("[[action]]\nwalk = [[0, 0]]\nstand = 1\n", "exactly one of"),
            (
                "[[action]]\nstand = 1\njoint = \"J\"\n",
                "line 3: `joint`: `joint` belongs to a reach",
            ),
            ("[[action]]\nwalkk = [[0, 0]]\n", "unknown field `walkk`"),
            ("", "no [[action]] tables"),
        ];
        for (text, expected) in cases {
            let message = parse(text).unwrap_err().to_string();
            assert!(
                message.contains(expected) && message.starts_with("scene.toml"),
                "{text:?}: {message}"
            );
        }
    }
}
