//! Motion Atlas: build, compare and sample statistical models of human motion capture, after
//! *Scaled Functional PCA for Human Motion Synthesis* (Du et al., MiG 2016).
//!
//! The modules follow the pipeline:
//! [`bvh`] (file format) → [`motion`] (skeleton, forward kinematics, quaternions).

pub mod analysis;
#[cfg(feature = "gui")]
pub mod app;
pub mod bvh;
#[cfg(feature = "cli")]
pub mod cli;
pub mod cluster;
pub mod database;
pub mod demo;
pub mod fsio;
pub mod functional;
pub mod fuzzing;
pub mod motion;
#[cfg(feature = "cli")]
pub mod plot;
pub mod progress;
pub mod reduce;
pub mod stats;
pub mod vector_exp;
