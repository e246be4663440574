//! Skeletons and motion in the representation the models use: per frame, the root translation
//! plus one unit quaternion (w, x, y, z) per joint; and forward kinematics (f64).
//!
//! ```
//! use motion_atlas::{bvh::Bvh, motion::Take};
//! let text = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Head\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 5 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.033333\n1 2 3 90 0 0 0 0 0\n";
//! let take = Take::from_bvh(&Bvh::parse(text.as_bytes()).unwrap()).unwrap();
//! let p = take.positions(0);
//! // Rotating the root 90° about Z turns the +Y bone into -X.
//! assert!((p[1] - glam::DVec3::new(1.0 - 10.0, 2.0, 3.0)).length() < 1e-12);
//! ```

mod fk;
mod rotation;
mod skeleton;
mod to_bvh;
mod units;

pub use fk::{forward_kinematics, Pose};
pub use rotation::{euler_to_quat, quat_to_euler, RotationOrder};
pub use skeleton::{EndSite, Joint, MotionError, Skeleton, Take, VaryingTranslation};
pub use units::{detect_up_axis_and_height, UpAxis, Units};
