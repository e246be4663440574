//! How a take moves: joint speeds and accelerations per frame, foot skating, pops and
//! stretches where the whole body rests, alone or against the captures it should resemble.
//!
//! Every figure is taken per frame over all joints (the largest joint speed or acceleration of
//! the frame), from the world positions of forward kinematics, in file units per second and per
//! second², so takes at different frame rates compare. A *pop* is a frame whose acceleration is
//! above the captures' largest (or, without captures, above [`DEFAULT_POP_ACCELERATION_CM`]).
//!
//! ```
//! use motion_atlas::analysis::{QualityParams, TakeMotion};
//! # let take = motion_atlas::demo::walk_take(&motion_atlas::demo::demo_takes().0[0]);
//! let motion = TakeMotion::measure(&take);
//! let report = motion.quality("walk.bvh", &QualityParams::default(), None).unwrap();
//! assert_eq!(report.frames, take.num_frames());
//! assert!(report.acceleration.max >= report.acceleration.p99);
//! ```

use glam::DVec3;

use super::skate::{FootSkate, SkateParams, foot_skate};
use crate::motion::{Pose, Side, Take, find_foot};

/// Acceleration above which a frame is a pop when no captures are given: 15,000 cm/s²
/// (about 17 cm per frame² at 30 fps, three times a brisk walk's largest).
pub const DEFAULT_POP_ACCELERATION_CM: f64 = 15_000.0;

/// Every joint slower than this (cm/s) means the whole body is at rest (the stillness a
/// standing clip requires too).
pub use crate::motion::REST_SPEED_CM;

/// The shortest stretch at rest that is reported (seconds).
pub const MIN_REST_SECONDS: f64 = 0.25;

/// Why a quality report cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum QualityError {
    #[error("{file}: no joint named `{name}` (the file's joints: {joints})")]
    UnknownFoot {
        file: String,
        name: String,
        joints: String,
    },
    #[error("{file}: {frames} frames; a speed needs 2 and an acceleration 3")]
    TooShort { file: String, frames: usize },
}

/// Thresholds and choices of a report.
#[derive(Clone, Debug, PartialEq)]
pub struct QualityParams {
    /// Feet (left, right) by joint name; `None` finds them by name (`LeftFoot`, `ankle_r`, …).
    pub feet: Option<[String; 2]>,
    /// The whole body is at rest where every joint is slower (cm/s).
    pub rest_speed_cm: f64,
    /// The shortest stretch at rest reported (seconds).
    pub min_rest_seconds: f64,
    /// Pop threshold without captures (cm/s²).
    pub default_pop_cm: f64,
}

impl Default for QualityParams {
    fn default() -> QualityParams {
        QualityParams {
            feet: None,
            rest_speed_cm: REST_SPEED_CM,
            min_rest_seconds: MIN_REST_SECONDS,
            default_pop_cm: DEFAULT_POP_ACCELERATION_CM,
        }
    }
}

/// The distribution over frames of the largest joint speed (or acceleration) of each frame.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Peaks {
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
    /// The joint and frame of the largest (for pooled captures, the file too).
    pub max_joint: String,
    pub max_frame: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_file: Option<String>,
}

/// A frame whose acceleration is above the pop threshold.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Pop {
    pub frame: usize,
    pub joint: String,
    /// File units per second².
    pub value: f64,
}

/// Frames `start..end` (exclusive) in which every joint is slower than the rest speed.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct RestStretch {
    pub start: usize,
    pub end: usize,
    pub seconds: f64,
}

/// Foot skating of both feet pooled ([`foot_skate`] per foot over the whole take).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SkateFigures {
    pub feet: [String; 2],
    pub contact_frames: usize,
    /// Mean horizontal slide per contact frame (file units).
    pub mean_slide: f64,
    /// Share of contact frames faster than 50 cm/s (0..1).
    pub fast_share: f64,
}

impl SkateFigures {
    fn new(feet: [String; 2], skate: FootSkate) -> SkateFigures {
        SkateFigures {
            feet,
            contact_frames: skate.contact_frames,
            mean_slide: skate.mean_slide(),
            fast_share: skate.fast_share(),
        }
    }
}

/// One file's figures against the captures' (file / captures; 1 is "as the captures").
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct QualityRatios {
    pub speed_p99: f64,
    pub speed_max: f64,
    pub acceleration_p99: f64,
    pub acceleration_max: f64,
    /// `None` where either side has no feet found or no contact frames.
    pub mean_slide: Option<f64>,
    pub fast_share: Option<f64>,
}

/// The quality report of one take.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MotionQuality {
    pub file: String,
    pub frames: usize,
    pub fps: f64,
    /// File units (`cm`, `m`, …, `unknown`).
    pub units: &'static str,
    /// File units per second.
    pub speed: Peaks,
    /// File units per second².
    pub acceleration: Peaks,
    pub skate: Option<SkateFigures>,
    /// The acceleration above which a frame is a pop (file units per second²).
    pub pop_threshold: f64,
    pub pops: Vec<Pop>,
    pub rest: Vec<RestStretch>,
    /// Against the captures, when given.
    pub ratios: Option<QualityRatios>,
}

/// The captures' figures pooled over all their frames.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CaptureFigures {
    pub files: usize,
    pub frames: usize,
    /// The captures' units (the figures are in them).
    pub units: &'static str,
    pub speed: Peaks,
    pub acceleration: Peaks,
    pub skate: Option<SkateFigures>,
}

/// The per-frame series of one take that every figure is taken from.
#[derive(Clone, Debug)]
pub struct TakeMotion {
    pub joint_names: Vec<String>,
    pub fps: f64,
    /// Centimetres per file unit (guessed from the height where the units are unknown).
    pub cm_per_unit: f64,
    /// World positions, frame-major (`frames × joints`).
    pub positions: Vec<DVec3>,
    /// `(value, joint)` of the largest joint speed between frames `f` and `f + 1`.
    pub speed: Vec<(f64, usize)>,
    /// `(value, joint)` of the largest joint acceleration at frame `f` (`0` and the last
    /// frame have none: `acceleration[f - 1]` is frame `f`'s).
    pub acceleration: Vec<(f64, usize)>,
    up: crate::motion::UpAxis,
    feet_found: Option<[usize; 2]>,
}

impl TakeMotion {
    /// Forward kinematics of every frame and the per-frame series.
    pub fn measure(take: &Take) -> TakeMotion {
        let joints = take.skeleton.num_joints();
        let frames = take.num_frames();
        let mut pose = Pose::new(&take.skeleton);
        let mut positions = Vec::with_capacity(frames * joints);
        for f in 0..frames {
            pose.compute(take, f);
            positions.extend_from_slice(&pose.positions);
        }
        let fps = 1.0 / take.frame_time;
        let at = |f: usize, j: usize| positions[f * joints + j];
        let largest = |value: &dyn Fn(usize) -> f64| {
            (0..joints)
                .map(|j| (value(j), j))
                .fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a })
        };
        let speed = (1..frames)
            .map(|f| largest(&|j| at(f, j).distance(at(f - 1, j)) * fps))
            .collect();
        let acceleration = (1..frames.saturating_sub(1))
            .map(|f| {
                largest(&|j| (at(f + 1, j) - 2.0 * at(f, j) + at(f - 1, j)).length() * fps * fps)
            })
            .collect();
        let cm_per_unit = take
            .skeleton
            .units
            .cm_per_unit()
            .unwrap_or(170.0 / take.skeleton.height.max(1e-9));
        let feet_found = match (
            find_foot(&take.skeleton, Side::Left),
            find_foot(&take.skeleton, Side::Right),
        ) {
            (Some(l), Some(r)) => Some([l, r]),
            _ => None,
        };
        TakeMotion {
            joint_names: take
                .skeleton
                .joints
                .iter()
                .map(|j| j.name.clone())
                .collect(),
            fps,
            cm_per_unit,
            positions,
            speed,
            acceleration,
            up: take.skeleton.up,
            feet_found,
        }
    }

    pub fn num_frames(&self) -> usize {
        self.positions.len() / self.joint_names.len().max(1)
    }

    /// The feet named in `params` (or found by name), as joint indices.
    fn feet(&self, file: &str, params: &QualityParams) -> Result<Option<[usize; 2]>, QualityError> {
        let Some(names) = &params.feet else {
            return Ok(self.feet_found);
        };
        let index = |name: &String| {
            self.joint_names
                .iter()
                .position(|j| j == name)
                .ok_or_else(|| QualityError::UnknownFoot {
                    file: file.to_string(),
                    name: name.clone(),
                    joints: self.joint_names.join(", "),
                })
        };
        Ok(Some([index(&names[0])?, index(&names[1])?]))
    }

    /// Both feet's skating pooled, or `None` without feet.
    fn skate(
        &self,
        file: &str,
        params: &QualityParams,
    ) -> Result<Option<SkateFigures>, QualityError> {
        let Some(feet) = self.feet(file, params)? else {
            return Ok(None);
        };
        Ok(Some(SkateFigures::new(
            feet.map(|j| self.joint_names[j].clone()),
            self.feet_skate(feet),
        )))
    }

    /// [`foot_skate`] of both `feet` (joint indices) over the whole take, pooled.
    fn feet_skate(&self, feet: [usize; 2]) -> FootSkate {
        let joints = self.joint_names.len();
        let skate_params = SkateParams::from_cm_per_unit(self.cm_per_unit);
        let mut pooled = FootSkate::default();
        for foot in feet {
            let track: Vec<DVec3> = self
                .positions
                .iter()
                .skip(foot)
                .step_by(joints)
                .copied()
                .collect();
            pooled.add(foot_skate(&track, self.up, self.fps, &skate_params));
        }
        pooled
    }

    /// Frames in which every joint is slower than `params.rest_speed_cm`, in stretches of at
    /// least `params.min_rest_seconds`.
    pub fn rest_stretches(&self, params: &QualityParams) -> Vec<RestStretch> {
        let limit = params.rest_speed_cm / self.cm_per_unit;
        let min_frames = (params.min_rest_seconds * self.fps).ceil().max(2.0) as usize;
        let mut out = Vec::new();
        let mut start = None;
        // Speed `f` joins frames `f` and `f + 1`: a still pair puts both frames at rest.
        for (f, &(v, _)) in self.speed.iter().chain([&(f64::INFINITY, 0)]).enumerate() {
            match (v < limit, start) {
                (true, None) => start = Some(f),
                (false, Some(s)) => {
                    let end = f + 1;
                    if end - s >= min_frames {
                        out.push(RestStretch {
                            start: s,
                            end,
                            seconds: (end - s) as f64 / self.fps,
                        });
                    }
                    start = None;
                }
                _ => {}
            }
        }
        out
    }

    /// The report of this take; `captures` (their figures and units' centimetres) sets the
    /// pop threshold and the ratios.
    pub fn quality(
        &self,
        file: &str,
        params: &QualityParams,
        captures: Option<(&CaptureFigures, f64)>,
    ) -> Result<MotionQuality, QualityError> {
        let frames = self.num_frames();
        if frames < 3 {
            return Err(QualityError::TooShort {
                file: file.to_string(),
                frames,
            });
        }
        // The captures' figures in this file's units.
        let to_file = captures.map_or(1.0, |(_, cm)| cm / self.cm_per_unit);
        let pop_threshold = match captures {
            Some((c, _)) => c.acceleration.max * to_file,
            None => params.default_pop_cm / self.cm_per_unit,
        };
        let pops = self
            .acceleration
            .iter()
            .enumerate()
            .filter(|(_, (v, _))| *v > pop_threshold)
            .map(|(i, &(value, j))| Pop {
                frame: i + 1,
                joint: self.joint_names[j].clone(),
                value,
            })
            .collect();
        let speed = peaks(&self.speed, 0, &self.joint_names);
        let acceleration = peaks(&self.acceleration, 1, &self.joint_names);
        let skate = self.skate(file, params)?;
        let ratios = captures.map(|(c, _)| {
            let ratio = |a: f64, b: f64| a / (b * to_file);
            let skate_ratio = |f: fn(&SkateFigures) -> f64, scaled: bool| match (&skate, &c.skate) {
                (Some(a), Some(b)) if a.contact_frames > 0 && b.contact_frames > 0 => {
                    Some(f(a) / (f(b) * if scaled { to_file } else { 1.0 }))
                }
                _ => None,
            };
            QualityRatios {
                speed_p99: ratio(speed.p99, c.speed.p99),
                speed_max: ratio(speed.max, c.speed.max),
                acceleration_p99: ratio(acceleration.p99, c.acceleration.p99),
                acceleration_max: ratio(acceleration.max, c.acceleration.max),
                mean_slide: skate_ratio(|s| s.mean_slide, true),
                fast_share: skate_ratio(|s| s.fast_share, false),
            }
        });
        Ok(MotionQuality {
            file: file.to_string(),
            frames,
            fps: self.fps,
            units: units_name(self.cm_per_unit),
            speed,
            acceleration,
            skate,
            pop_threshold,
            pops,
            rest: self.rest_stretches(params),
            ratios,
        })
    }
}

/// The captures' figures pooled over every frame of every take (`(name, motion)` each);
/// returned with the captures' centimetres per unit.
pub fn capture_figures(
    captures: &[(String, TakeMotion)],
    params: &QualityParams,
) -> Result<(CaptureFigures, f64), QualityError> {
    let cm = captures.first().map_or(1.0, |(_, m)| m.cm_per_unit);
    let mut speed: Vec<(f64, String, usize, usize)> = Vec::new();
    let mut acceleration = Vec::new();
    let mut skate = FootSkate::default();
    let mut feet_names = None;
    for (name, m) in captures {
        if m.num_frames() < 3 {
            return Err(QualityError::TooShort {
                file: name.clone(),
                frames: m.num_frames(),
            });
        }
        // Pooled in the first capture's units.
        let scale = m.cm_per_unit / cm;
        let label = |series: &[(f64, usize)], offset: usize| {
            series
                .iter()
                .enumerate()
                .map(|(f, &(v, j))| (v * scale, name.clone(), f + offset, j))
                .collect::<Vec<_>>()
        };
        speed.extend(label(&m.speed, 0));
        acceleration.extend(label(&m.acceleration, 1));
        if let Some(feet) = m.feet(name, params)? {
            let mut s = m.feet_skate(feet);
            s.total_slide *= scale;
            skate.add(s);
            feet_names.get_or_insert(feet.map(|j| m.joint_names[j].clone()));
        }
    }
    let pooled = |series: &[(f64, String, usize, usize)]| {
        let mut values: Vec<f64> = series.iter().map(|s| s.0).collect();
        values.sort_by(f64::total_cmp);
        let top = series
            .iter()
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, file, frame, j)| (file.clone(), *frame, *j));
        let joint = |file: &str, j: usize| {
            captures
                .iter()
                .find(|(n, _)| n == file)
                .map_or(String::new(), |(_, m)| m.joint_names[j].clone())
        };
        Peaks {
            p50: quantile(&values, 0.5),
            p99: quantile(&values, 0.99),
            max: values.last().copied().unwrap_or(0.0),
            max_joint: top.as_ref().map_or(String::new(), |(f, _, j)| joint(f, *j)),
            max_frame: top.as_ref().map_or(0, |t| t.1),
            max_file: top.map(|t| t.0),
        }
    };
    let frames = captures.iter().map(|(_, m)| m.num_frames()).sum();
    Ok((
        CaptureFigures {
            files: captures.len(),
            frames,
            units: units_name(cm),
            speed: pooled(&speed),
            acceleration: pooled(&acceleration),
            skate: feet_names.map(|f| SkateFigures::new(f, skate)),
        },
        cm,
    ))
}

/// The `q`-quantile of sorted values (nearest rank, as the walk checks take theirs).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    match sorted.len() {
        0 => 0.0,
        n => sorted[((n - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize],
    }
}

/// p50, p99 and the largest of a per-frame series whose index `i` is frame `i + offset`.
fn peaks(series: &[(f64, usize)], offset: usize, joints: &[String]) -> Peaks {
    let mut values: Vec<f64> = series.iter().map(|s| s.0).collect();
    values.sort_by(f64::total_cmp);
    let top = series
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.0.total_cmp(&b.1.0));
    Peaks {
        p50: quantile(&values, 0.5),
        p99: quantile(&values, 0.99),
        max: values.last().copied().unwrap_or(0.0),
        max_joint: top.map_or(String::new(), |(_, &(_, j))| joints[j].clone()),
        max_frame: top.map_or(0, |(i, _)| i + offset),
        max_file: None,
    }
}

/// The short name of the units whose centimetres per unit is `cm`.
fn units_name(cm: f64) -> &'static str {
    use crate::motion::Units;
    [
        Units::Metres,
        Units::Centimetres,
        Units::Millimetres,
        Units::Inches,
        Units::CmuUnits,
    ]
    .into_iter()
    .find(|u| u.cm_per_unit() == Some(cm))
    .unwrap_or(Units::Unknown)
    .short_name()
}
