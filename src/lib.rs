//! Motion Atlas: build, compare and sample statistical models of human motion capture, after
//! *Scaled Functional PCA for Human Motion Synthesis* (Du et al., MiG 2016).
//!
//! The modules follow the pipeline, each using only those above it in this list
//! (`tests/architecture.rs` checks it):
//!
//! - support, used anywhere: [`progress`] (progress and cancellation), [`fsio`] (atomic
//!   writes), [`vector_exp`] (vectorized exponential, log-sum-exp), [`cluster`] (k-means++);
//! - [`bvh`]: the BVH file format, read and written; [`gltf_asset`]: glTF characters read
//!   whole (skeleton, meshes, materials) for retargeting onto and writing back;
//! - [`motion`]: skeletons, forward kinematics, rotations, units, segmentation, foot locking;
//! - [`functional`]: B-spline curves of the motion and its registration (warps); [`export`]:
//!   takes written as BVH or binary glTF;
//! - [`database`]: database descriptions, primitives, the prepared-data cache;
//! - [`reduce`]: FPCA, normalized FPCA, SFPCA, PCA and the DP-BGPLVM;
//! - [`stats`]: the Gaussian mixture, sampling, constrained synthesis, walks, model files;
//! - [`analysis`]: reconstruction errors, error curves, latent maps, foot skating;
//! - `plot` (figures of the analysis, with the `cli` feature) and [`demo`] (the generated demo
//!   database);
//! - `app` (the explorer, `gui` feature), `cli` (the command line, `cli` feature) and
//!   [`fuzzing`] (the fuzz targets' checks).

pub mod analysis;
#[cfg(feature = "gui")]
pub mod app;
pub mod bvh;
#[cfg(feature = "cli")]
pub mod cli;
pub mod cluster;
pub mod database;
pub mod demo;
pub mod export;
pub mod fsio;
pub mod functional;
pub mod fuzzing;
pub mod gltf_asset;
pub mod motion;
#[cfg(feature = "cli")]
pub mod plot;
pub mod progress;
pub mod reduce;
pub mod stats;
pub mod vector_exp;
