//! Motion primitives on real data: step detection, DTW, root normalization, quaternion
//! continuity, the database build, its cache and the npz export.
//!
//! The tests are grouped by part: step detection (`steps`), alignment (`alignment`), the
//! database build (`database`).

#[path = "../common/mod.rs"]
mod common;

mod alignment;
mod database;
mod steps;

use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};
use motion_atlas::bvh::Bvh;
use motion_atlas::database::{
    CacheOutcome, DatabaseConfig, DatabaseError, NoProgress, build_database, load_or_build,
};
use motion_atlas::motion::{
    Clip, Side, StepParams, Take, align, align_across_clips, make_continuous, normalize_root,
    resample, segment_steps,
};

fn take(path: &Path) -> Take {
    let bvh = Bvh::from_path(path).unwrap_or_else(|e| panic!("{e}"));
    Take::from_bvh(&bvh).unwrap()
}

fn bandai_walks(shared: &Path) -> Vec<PathBuf> {
    let dir = shared.join("mocap/bandai-namco/dataset-2/data");
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            n.starts_with("dataset-2_walk_") && n.ends_with(".bvh")
        })
        .collect();
    files.sort();
    files
}

/// Writes a database description to `dir/db.toml`.
fn write_config(dir: &Path, text: &str) -> PathBuf {
    let path = dir.join("db.toml");
    std::fs::write(&path, text).unwrap();
    path
}
