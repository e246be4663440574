//! Frame rates: a take resampled to another rate, its duration in seconds kept (rotations by
//! quaternion slerp, translations linearly).

use glam::DQuat;

use super::skeleton::{Take, VaryingTranslation};

/// Why a take cannot be resampled.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ResampleError {
    #[error("a frame rate must be a positive number of frames per second, not {0}")]
    BadRate(f64),
}

impl Take {
    /// Frames per second.
    pub fn fps(&self) -> f64 {
        1.0 / self.frame_time
    }

    /// The take at `fps`: frames at `k / fps` seconds for every `k` within its duration
    /// (`(frames − 1) × frame time`, to a thousandth of a frame), so the duration is kept to
    /// within one new frame.
    ///
    /// ```
    /// use motion_atlas::bvh::Bvh;
    /// use motion_atlas::motion::Take;
    /// let text = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 3\nFrame Time: 0.5\n0 0 0 0 0 0\n1 0 0 0 0 0\n2 0 0 0 0 90\n";
    /// let take = Take::from_bvh(&Bvh::parse(text.as_bytes()).unwrap()).unwrap();
    /// let fast = take.resampled(4.0).unwrap();
    /// assert_eq!(fast.num_frames(), 5);
    /// assert!((fast.root_translation[1].x - 0.5).abs() < 1e-12);
    /// ```
    pub fn resampled(&self, fps: f64) -> Result<Take, ResampleError> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(ResampleError::BadRate(fps));
        }
        let n = self.num_frames();
        let nj = self.skeleton.num_joints();
        if n < 2 || (fps - self.fps()).abs() < 1e-9 * fps {
            return Ok(Take {
                frame_time: 1.0 / fps,
                ..self.clone()
            });
        }
        let duration = (n - 1) as f64 * self.frame_time;
        // A thousandth of a frame of slack: frame times are written with six digits
        // (0.0333333), so 15 frames of them are a hair short of 0.5 s.
        let frames = (duration * fps + 1e-3).floor() as usize + 1;
        let at = |k: usize| {
            let x = (k as f64 / fps / self.frame_time).min((n - 1) as f64);
            let i = (x.floor() as usize).min(n - 2);
            (i, x - i as f64)
        };
        let mut rotations = Vec::with_capacity(frames * nj);
        let mut root_translation = Vec::with_capacity(frames);
        for k in 0..frames {
            let (i, t) = at(k);
            root_translation.push(self.root_translation[i].lerp(self.root_translation[i + 1], t));
            let (a, b) = (self.frame_rotations(i), self.frame_rotations(i + 1));
            rotations.extend(a.iter().zip(b).map(|(p, q)| slerp(*p, *q, t)));
        }
        let varying = self
            .varying
            .iter()
            .map(|v| VaryingTranslation {
                joint: v.joint,
                values: (0..frames)
                    .map(|k| {
                        let (i, t) = at(k);
                        v.values[i].lerp(v.values[i + 1], t)
                    })
                    .collect(),
            })
            .collect();
        Ok(Take {
            skeleton: self.skeleton.clone(),
            frame_time: 1.0 / fps,
            root_translation,
            rotations,
            varying,
        })
    }
}

/// Slerp along the shorter arc.
fn slerp(a: DQuat, b: DQuat, t: f64) -> DQuat {
    let b = if a.dot(b) < 0.0 { -b } else { b };
    a.slerp(b, t).normalize()
}
