//! Shared helpers of the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The `shared/` folder beside the repository (or `$MOTION_ATLAS_SHARED`), when present.
///
/// Tests that read real data call this and return early (printing why) only when the folder
/// is absent; when it is present every check must pass.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("MOTION_ATLAS_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    if dir.join("mocap").is_dir() {
        Some(dir)
    } else {
        eprintln!(
            "note: {} not found; real-data checks not run",
            dir.display()
        );
        None
    }
}

/// All `.bvh` files under `shared/mocap`, sorted.
pub fn shared_bvh_files(shared: &std::path::Path) -> Vec<PathBuf> {
    motion_atlas::fsio::find_bvh_files(&shared.join("mocap"))
}
