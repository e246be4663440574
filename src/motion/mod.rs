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

mod clip;
mod continuity;
mod dtw;
pub mod features;
mod fk;
mod fk_adjoint;
mod fk_lanes;
mod floor;
mod footlock;
mod from_bvh;
mod mirror;
mod name_map;
mod names;
mod normalize;
mod resample;
pub mod retarget;
mod rotation;
mod segment;
mod skeleton;
mod steps;
mod to_bvh;
mod units;

pub use clip::Clip;
pub use continuity::{align_across_clips, make_continuous};
pub use dtw::{Alignment, align, resample};
pub use fk::{Pose, forward_kinematics};
pub(crate) use fk_adjoint::{FkScratch, frame_error};
pub(crate) use fk_lanes::LaneFrames;
pub use floor::{foot_chain, lowest_foot_point};
pub use footlock::{FootLockParams, FootLockReport, Leg, find_leg, lock_feet, lock_planted_feet};
pub use from_bvh::detect_up_axis_and_height;
pub use mirror::{MirrorError, mirrored, partners};
pub use name_map::{NameFamily, NameMap};
pub use names::{Side, find_foot, find_hand, find_upper_leg, joint_side, words};
pub use normalize::{Placement, canonical_forward, heading, normalize_root};
pub use resample::ResampleError;
pub use rotation::{RotationOrder, euler_to_quat, quat_to_euler};
pub use segment::{
    FootContacts, SegmentError, Segmentation, foot_contacts, segment_steps, track_speeds,
};
pub use skeleton::{EndSite, Joint, MotionError, Skeleton, Take, VaryingTranslation};
pub use steps::{Interval, REST_SPEED_CM, Step, StepDirection, StepKind, StepParams};
pub use units::{Units, UnitsError, UpAxis};
