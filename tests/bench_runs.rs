//! Every `motion-atlas bench …` subcommand runs on its smallest input (the built-in demo
//! database, a few points, one repeat) and prints its figures, so that the benchmarks the
//! README and `docs/` quote keep working; the figures themselves are not checked (timings do
//! not belong in tests). Benchmarks of the shared captures run when `../shared` is present
//! (and must, under `CI=true`).

mod common;

use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;

/// The demo database written once for these runs.
fn demo_toml() -> &'static PathBuf {
    static TOML: OnceLock<PathBuf> = OnceLock::new();
    TOML.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("bench-runs-demo");
        motion_atlas::demo::write_demo_database(&dir).expect("write the demo database")
    })
}

/// Runs `motion-atlas bench ARGS` from the repository root; fails with its stderr unless it
/// succeeds and prints at least `lines` lines. Returns what it printed.
fn bench(args: &[&str], lines: usize) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .arg("bench")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run motion-atlas");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "`bench {}` failed ({}):\n{}",
        args.join(" "),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.lines().count() >= lines,
        "`bench {}` printed fewer than {lines} lines:\n{stdout}",
        args.join(" ")
    );
    stdout
}

/// The bench subcommands clap knows, so that a new one cannot go untested.
fn bench_subcommands() -> Vec<String> {
    use clap::CommandFactory;
    let cli = motion_atlas::cli::Cli::command();
    let bench = cli.find_subcommand("bench").expect("a bench command");
    bench
        .get_subcommands()
        .map(|c| c.get_name().to_string())
        .collect()
}

/// The subcommands each test below runs.
const ON_THE_DEMO: [&str; 12] = [
    "parse",
    "build-db",
    "sfpca",
    "sample",
    "tsne",
    "mixture",
    "walk",
    "scene",
    "gplvm",
    "bounded-fits",
    "sfpca-robustness",
    "synthesis",
];
const ON_THE_SHARED_CAPTURES: [&str; 2] = ["paper-scale", "retarget"];
const OF_THE_EXPLORER: [&str; 1] = ["gui"];

#[test]
fn every_bench_subcommand_is_run_here() {
    let run: Vec<&str> = ON_THE_DEMO
        .iter()
        .chain(&ON_THE_SHARED_CAPTURES)
        .chain(&OF_THE_EXPLORER)
        .copied()
        .collect();
    for name in bench_subcommands() {
        assert!(
            run.contains(&name.as_str()),
            "`bench {name}` is not run by tests/bench_runs.rs"
        );
    }
}

#[test]
fn the_benchmarks_run_on_the_demo() {
    let db = demo_toml().to_str().expect("a UTF-8 path").to_string();
    let db = db.as_str();
    let p = "walk_leftStance";
    let stdout = bench(&["parse", "tests/data/good", "--repeat", "1"], 1);
    assert!(stdout.contains("MB/s"), "{stdout}");
    bench(&["build-db", db, "--repeat", "1"], 1);
    bench(
        &[
            "sfpca",
            db,
            "--primitive",
            p,
            "--dims",
            "3",
            "--repeat",
            "1",
        ],
        1,
    );
    bench(
        &["sample", db, "--primitive", p, "--dims", "3", "--n", "10"],
        1,
    );
    bench(&["tsne", "--points", "60", "--iterations", "50"], 1);
    bench(
        &[
            "mixture",
            "--points",
            "100",
            "--components",
            "2",
            "--iterations",
            "5",
        ],
        1,
    );
    bench(&["walk", db, "--dims", "3", "--repeat", "1"], 2);
    let scene = bench(&["scene", "--repeat", "1"], 3);
    assert!(scene.contains("scene from scratch"), "{scene}");
    let gplvm = [
        "gplvm",
        db,
        "--primitive",
        p,
        "--dims",
        "2",
        "--max-iterations",
        "5",
    ];
    bench(&gplvm, 1);
    let bounded = [
        "bounded-fits",
        db,
        "--primitive",
        p,
        "--dims",
        "3",
        "--sfpca-only",
    ];
    bench(&bounded, 2);
    let robustness = [
        "sfpca-robustness",
        db,
        "--primitives",
        p,
        "--seeds",
        "0",
        "--dims",
        "3",
        "--fits",
        "single",
    ];
    bench(&robustness, 2);
    let synthesis = [
        "synthesis",
        db,
        "--primitive",
        "reach_rightHand",
        "--dims",
        "3",
        "--count",
        "2",
    ];
    bench(&synthesis, 1);
}

#[test]
fn the_benchmarks_of_the_shared_captures_run() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let take = shared.join("mocap/bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh");
    let take = take.to_str().expect("a UTF-8 path");
    bench(&["retarget", take, "--repeat", "1"], 1);
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("bench-runs-paper-scale");
    let mocap = shared.join("mocap");
    let args = [
        "paper-scale",
        "--frames",
        "20000",
        "--out",
        out.to_str().expect("a UTF-8 path"),
        "--mocap",
        mocap.to_str().expect("a UTF-8 path"),
    ];
    let stdout = bench(&args, 3);
    assert!(stdout.contains("cost against clips"), "{stdout}");
}

#[cfg(feature = "gui")]
#[test]
fn the_explorer_benchmark_runs() {
    let args = [
        "gui",
        "--skeletons",
        "1",
        "--frames",
        "2",
        "--gallery",
        "4",
        "--during-tsne",
        "0",
        "--gallery-database",
        "none",
        "--character-vertices",
        "500",
    ];
    bench(&args, 1);
}
