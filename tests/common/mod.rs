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

/// The skate of each step's stance foot over the step's frames (steps as `synthesize --json`
/// reports them), as the captured steps are measured; `cm` centimetres per file unit.
pub fn stance_skate(
    take: &motion_atlas::motion::Take,
    steps: &[serde_json::Value],
    cm: f64,
) -> motion_atlas::analysis::FootSkate {
    use motion_atlas::analysis::{FootSkate, SkateParams, foot_skate, joint_tracks};
    use motion_atlas::motion::{Side, find_foot};
    let params = SkateParams::from_cm_per_unit(cm);
    let feet: Vec<usize> = [Side::Left, Side::Right]
        .iter()
        .map(|s| find_foot(&take.skeleton, *s).unwrap())
        .collect();
    let tracks = joint_tracks(take, &feet);
    let mut out = FootSkate::default();
    for s in steps {
        let side = if s["stance"] == "left" { 0 } else { 1 };
        let (a, b) = (
            s["start_frame"].as_u64().unwrap() as usize,
            s["end_frame"].as_u64().unwrap() as usize,
        );
        out.add(foot_skate(
            &tracks[side][a..b],
            take.skeleton.up,
            1.0 / take.frame_time,
            &params,
        ));
    }
    out
}

/// Skate and frame-to-frame joint displacements of the captured steps the step models were
/// built from (models without steps are left out); `cm` centimetres per file unit.
pub fn captured_steps_of(
    models: &[motion_atlas::stats::MotionModel],
    cm: f64,
) -> motion_atlas::analysis::CapturedSteps {
    use motion_atlas::analysis::{CapturedSteps, captured_steps};
    let mut all = CapturedSteps::default();
    for m in models {
        let Some(steps) = m.steps.as_ref() else {
            continue;
        };
        let files: Vec<PathBuf> = m.source.files.iter().map(PathBuf::from).collect();
        let c = captured_steps(&files, steps.stance, &steps.kinds, cm).unwrap();
        all.steps += c.steps;
        all.skate.add(c.skate);
        all.displacements.extend(c.displacements);
    }
    all.displacements.sort_by(f64::total_cmp);
    all
}
