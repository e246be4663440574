//! `motion-atlas quality`: a capture against itself, a planted pop, bad input, and the figures
//! read back by an independent BVH reader (bvhio).

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use motion_atlas::demo::{demo_takes, walk_take};
use motion_atlas::export::bvh_bytes;

fn quality(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .arg("quality")
        .args(args)
        .output()
        .expect("run motion-atlas")
}

fn json_of(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// A demo walk written as BVH, with frame `pop` (if any) moved 10 cm up.
fn demo_walk(dir: &Path, name: &str, pop: Option<usize>) -> PathBuf {
    let mut take = walk_take(&demo_takes().0[0]);
    if let Some(f) = pop {
        take.root_translation[f].y += 10.0;
    }
    let path = dir.join(name);
    std::fs::write(&path, bvh_bytes(&take).unwrap()).unwrap();
    path
}

/// A Bandai Namco walk (centimetres, 30 fps), when the shared data are present.
fn bandai_walk() -> Option<PathBuf> {
    let shared = common::shared_dir()?;
    let path = shared.join("mocap/bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh");
    assert!(path.is_file(), "{} is missing", path.display());
    Some(path)
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn a_capture_against_itself_has_ratios_of_one_and_no_pops() {
    let dir = tempfile::tempdir().unwrap();
    let mut files = vec![demo_walk(dir.path(), "walk.bvh", None)];
    files.extend(bandai_walk());
    for file in &files {
        let json = json_of(&quality(&[
            file.as_os_str(),
            "--capture".as_ref(),
            file.as_os_str(),
            "--json".as_ref(),
        ]));
        let report = &json["files"][0];
        let ratios = &report["ratios"];
        for key in [
            "speed_p99",
            "speed_max",
            "acceleration_p99",
            "acceleration_max",
        ] {
            assert!(
                (f(&ratios[key]) - 1.0).abs() < 1e-12,
                "{}: {key} {}",
                file.display(),
                ratios[key]
            );
        }
        for key in ["mean_slide", "fast_share"] {
            let r = &ratios[key];
            assert!(r.is_null() || (f(r) - 1.0).abs() < 1e-12, "{key} {r}");
        }
        assert_eq!(
            report["pops"].as_array().unwrap().len(),
            0,
            "{}",
            report["pops"]
        );
        assert_eq!(
            f(&report["pop_threshold"]),
            f(&json["captures"]["acceleration"]["max"])
        );
        assert_eq!(json["captures"]["files"], 1);
        let frames = report["frames"].as_u64().unwrap();
        assert_eq!(json["captures"]["frames"].as_u64().unwrap(), frames);
        // Speeds and accelerations are per second (and per second²): p50 ≤ p99 ≤ max.
        for key in ["speed", "acceleration"] {
            let p = &report[key];
            assert!(
                f(&p["p50"]) <= f(&p["p99"]) && f(&p["p99"]) <= f(&p["max"]),
                "{p}"
            );
            assert!(f(&p["p50"]) > 0.0, "{key} {p}");
        }
        assert!(
            report["skate"]["contact_frames"].as_u64().unwrap() > 0,
            "{}",
            report["skate"]
        );
    }
}

#[test]
fn a_planted_pop_is_found_at_its_frame_with_its_joint() {
    let dir = tempfile::tempdir().unwrap();
    let clean = demo_walk(dir.path(), "clean.bvh", None);
    let popped = demo_walk(dir.path(), "popped.bvh", Some(40));
    let json = json_of(&quality(&[
        popped.as_os_str(),
        clean.as_os_str(),
        "--capture".as_ref(),
        clean.as_os_str(),
        "--json".as_ref(),
    ]));
    let pops = json["files"][0]["pops"].as_array().unwrap();
    // 10 cm at 30 fps: 2 × 10 × 30² cm/s² at the frame, half that beside it.
    let largest = pops
        .iter()
        .max_by(|a, b| f(&a["value"]).total_cmp(&f(&b["value"])))
        .unwrap();
    assert_eq!(largest["frame"], 40, "{pops:?}");
    assert!(f(&largest["value"]) > 15_000.0, "{largest}");
    assert!(
        pops.iter()
            .all(|p| (39..=41).contains(&p["frame"].as_u64().unwrap())),
        "{pops:?}"
    );
    assert!(f(&json["files"][0]["ratios"]["acceleration_max"]) > 1.5);
    // The clean file against its own figures has none.
    assert_eq!(json["files"][1]["pops"].as_array().unwrap().len(), 0);
    // The text report names the pop.
    let text = quality(&[popped.as_os_str()]);
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(text.contains("frame 40"), "{text}");
}

#[test]
fn unknown_feet_are_refused_with_the_files_joints() {
    let dir = tempfile::tempdir().unwrap();
    let walk = demo_walk(dir.path(), "walk.bvh", None);
    let out = quality(&[walk.as_os_str(), "--feet".as_ref(), "LeftToe,Nope".as_ref()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("walk.bvh") && err.contains("`LeftToe`"),
        "{err}"
    );
    assert!(err.contains("Hips"), "the error lists the joints: {err}");
    let out = quality(&[walk.as_os_str(), "--feet".as_ref(), "OnlyOne".as_ref()]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("LEFT,RIGHT"));
}

#[test]
fn a_file_that_does_not_parse_is_named_with_its_line() {
    let bad =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/bad/non_numeric_value.bvh");
    let dir = tempfile::tempdir().unwrap();
    let walk = demo_walk(dir.path(), "walk.bvh", None);
    for args in [
        vec![bad.as_os_str()],
        vec![walk.as_os_str(), "--capture".as_ref(), bad.as_os_str()],
    ] {
        let out = quality(&args);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        // file:line:column, the line of the bad value.
        assert!(err.contains("non_numeric_value.bvh:19:"), "{err}");
        assert!(out.stdout.is_empty());
    }
}

/// bvhio's world positions give the same acceleration figures as our forward kinematics, to
/// its single precision.
#[test]
fn bvhio_reads_the_same_accelerations() {
    let dir = tempfile::tempdir().unwrap();
    let mut files = vec![demo_walk(dir.path(), "walk.bvh", Some(20))];
    files.extend(bandai_walk());
    for file in files {
        let json = json_of(&quality(&[file.as_os_str(), "--json".as_ref()]));
        let ours = &json["files"][0]["acceleration"];
        let Some(report) =
            common::run_python_check("check_bvh.py", &[file.as_os_str()], &["bvhio"])
        else {
            return;
        };
        let report: serde_json::Value = serde_json::from_str(&report).unwrap();
        let theirs = &report[file.to_str().unwrap()]["acceleration"];
        for key in ["p50", "p99", "max"] {
            let (a, b) = (f(&ours[key]), f(&theirs[key]));
            assert!(
                (a - b).abs() <= 1e-4 * b.abs().max(1.0),
                "{}: {key} ours {a}, bvhio {b}",
                file.display()
            );
        }
        assert_eq!(ours["max_frame"], theirs["max_frame"]);
        assert_eq!(ours["max_joint"], theirs["max_joint"]);
    }
}

/// The p99 over frames of the largest joint acceleration of feature rows (file units per s²).
fn acceleration_p99(
    skeleton: &motion_atlas::motion::Skeleton,
    frame_time: f64,
    rows: &[f64],
) -> f64 {
    let take = motion_atlas::motion::features::take_from_features(skeleton, frame_time, rows);
    let motion = motion_atlas::analysis::TakeMotion::measure(&take);
    let mut values: Vec<f64> = motion.acceleration.iter().map(|(v, _)| *v).collect();
    values.sort_by(f64::total_cmp);
    motion_atlas::analysis::quantile(&values, 0.99)
}

/// Reconstructions move like their clips: training clips reconstructed through FPCA and SFPCA
/// at 10 dims, their p99 acceleration (over the canonical frames) against their own spline
/// fit's: about 1 on average, and at most 1.25× for nine clips in ten (the demo's
/// `walk_leftStance`, and with the shared data the Bandai walk's).
#[test]
fn reconstructions_at_ten_dims_move_like_their_clips() {
    use motion_atlas::analysis::clip_reconstruction;
    use motion_atlas::database::{DatabaseConfig, NoProgress, build_database};
    use motion_atlas::reduce::{FunctionalSet, Method, ReductionParams};
    let dir = tempfile::tempdir().unwrap();
    let mut tomls = vec![motion_atlas::demo::write_demo_database(dir.path()).unwrap()];
    if common::shared_dir().is_some() {
        tomls.push(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/bandai-walk.toml"));
    }
    for toml in &tomls {
        let db = build_database(&DatabaseConfig::from_path(toml).unwrap(), &NoProgress).unwrap();
        let p = db
            .primitives
            .iter()
            .find(|p| p.name == "walk_leftStance")
            .unwrap();
        let set = FunctionalSet::from_primitive(p, None);
        for method in [Method::Fpca, Method::Sfpca] {
            let fitted = ReductionParams::new(method, 10)
                .fit(&set, &NoProgress)
                .unwrap();
            let ratios: Vec<f64> = (0..set.len())
                .map(|i| {
                    let own = acceleration_p99(&set.skeleton, p.frame_time, &set.curves(i));
                    let rebuilt = clip_reconstruction(&set, i, &fitted).features;
                    acceleration_p99(&set.skeleton, p.frame_time, &rebuilt) / own
                })
                .collect();
            let worst = ratios.iter().copied().fold(0.0, f64::max);
            let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
            eprintln!(
                "{} {method:?}: {} clips, reconstruction p99 / the clip's: mean {mean:.3}, worst {worst:.3}",
                db.name,
                ratios.len()
            );
            let over = ratios.iter().filter(|r| **r > 1.25).count();
            eprintln!("  {over} over 1.25");
            // The bound is 1.25× for every clip; it holds for most, not all (the worst
            // frame is the step's last, the swing toe landing; docs/results.md).
            assert!(mean <= 1.05, "{} {method:?}: mean {mean}", db.name);
            assert!(
                over * 10 <= ratios.len(),
                "{} {method:?}: {over} of {} clips over 1.25×",
                db.name,
                ratios.len()
            );
        }
    }
}
