//! Shared helpers of the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The `shared/` folder beside the repository (or `$MOTION_ATLAS_SHARED`), when present.
///
/// Tests that read real data call this and return early (printing why) only when the folder
/// is absent outside CI; when it is present every check must pass, and under `CI=true` a
/// missing folder fails the test instead of skipping it.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("MOTION_ATLAS_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    if dir.join("mocap").is_dir() {
        Some(dir)
    } else if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!(
            "CI=true but {} is missing: real-data checks must run in CI",
            dir.join("mocap").display()
        );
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

/// Runs `tests/python/<script>` with `$MOTION_ATLAS_PYTHON` (CI sets it, and then the check
/// must run and pass) or else a `python3` that has `modules`. Returns its stdout, or `None`
/// when no suitable Python exists outside CI. Panics with the output when the check fails.
pub fn run_python_check(
    script: &str,
    args: &[&std::ffi::OsStr],
    modules: &[&str],
) -> Option<String> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/python")
        .join(script);
    let required = std::env::var_os("MOTION_ATLAS_PYTHON");
    let python = required.clone().unwrap_or_else(|| "python3".into());
    if required.is_none() {
        let import = format!("import {}", modules.join(", "));
        let ok = std::process::Command::new(&python)
            .args(["-c", &import])
            .stderr(std::process::Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !ok {
            eprintln!("note: no python3 with {modules:?}; set MOTION_ATLAS_PYTHON to run {script}");
            return None;
        }
    }
    let out = std::process::Command::new(&python)
        .arg(&path)
        .args(args)
        .output()
        .expect("run python");
    assert!(
        out.status.success(),
        "{script} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    Some(String::from_utf8_lossy(&out.stdout).into_owned())
}
