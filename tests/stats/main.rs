//! The statistical motion model: mixture selection, sampling to BVH, model files and
//! constrained synthesis, on synthetic data and on the Bandai captures in `../shared`.
//!
//! The tests are grouped by part: mixtures and the BIC search (`mixture`), sampling and
//! constrained synthesis (`sampling`), model files (`model_files`), the commands (`cli`).

#[path = "../common/mod.rs"]
mod common;

mod cli;
mod mixture;
mod model_files;
mod sampling;

use std::path::{Path, PathBuf};

use glam::DVec3;
use motion_atlas::bvh::Bvh;
use motion_atlas::database::{DatabaseConfig, NoProgress, Primitive, build_database};
use motion_atlas::motion::{RotationOrder, Take, features};
use motion_atlas::reduce::{FunctionalSet, Method};
use motion_atlas::stats::{
    BicSearch, Constraint, FrameRef, Gmm, GmmParams, ModelFileError, ModelParams, MotionModel,
    SynthesisParams, decode_model, encode_model, load_model, save_model, select_by_bic,
    select_by_bic_with, synthesize,
};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

fn rng(seed: u64) -> rand_xoshiro::Xoshiro256PlusPlus {
    rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed)
}

fn bandai(toml: &str) -> Option<Vec<Primitive>> {
    common::shared_dir()?;
    let config =
        DatabaseConfig::from_path(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(toml)).unwrap();
    Some(build_database(&config, &NoProgress).unwrap().primitives)
}

fn walk_model(method: Method, dims: usize) -> Option<(Primitive, MotionModel)> {
    let p = bandai("assets/bandai-walk.toml")?.swap_remove(0);
    let m = MotionModel::build(
        &p,
        "bandai-walk",
        &ModelParams::new(method, dims),
        &NoProgress,
    )
    .unwrap();
    Some((p, m))
}
