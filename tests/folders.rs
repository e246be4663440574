//! Folders of captures from several sources: grouped by skeleton, name-mapped, converted to
//! one unit per group, every file in a group or listed with its reason.

mod common;

use std::path::{Path, PathBuf};

use motion_atlas::bvh::{Bvh, NodeKind};
use motion_atlas::database::{FolderParams, NoProgress, Rule, build_folder};

fn demo_walks(dir: &Path) -> Vec<PathBuf> {
    let toml = motion_atlas::demo::write_demo_database(&dir.join("demo")).unwrap();
    motion_atlas::fsio::find_bvh_files(toml.parent().unwrap())
        .into_iter()
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with("walk"))
        .collect()
}

/// The same capture as a Mixamo export would name it (`mixamorig:` prefixes), in metres.
fn mixamo_in_metres(source: &Path, out: &Path) {
    let mut bvh = Bvh::from_path(source).unwrap();
    for n in &mut bvh.nodes {
        if n.kind != NodeKind::EndSite {
            n.name = format!("mixamorig:{}", n.name);
        }
        n.offset = n.offset.map(|v| v / 100.0);
    }
    let positions: Vec<usize> = bvh
        .nodes
        .iter()
        .flat_map(|n| {
            n.channels
                .iter()
                .enumerate()
                .filter(|(_, c)| !c.is_rotation())
                .map(|(i, _)| n.first_channel + i)
                .collect::<Vec<_>>()
        })
        .collect();
    for f in 0..bvh.frames {
        for &c in &positions {
            bvh.values[f * bvh.num_channels + c] /= 100.0;
        }
    }
    std::fs::write(out, bvh.to_bvh_string()).unwrap();
}

/// The capture played backwards in time.
fn reversed(source: &Path, out: &Path) {
    let mut bvh = Bvh::from_path(source).unwrap();
    let rows: Vec<Vec<f64>> = bvh
        .values
        .chunks_exact(bvh.num_channels)
        .rev()
        .map(<[f64]>::to_vec)
        .collect();
    bvh.values = rows.concat();
    std::fs::write(out, bvh.to_bvh_string()).unwrap();
}

/// `build-db --json ARGS…`, which must succeed, as JSON.
fn build_db_json(args: &[&std::ffi::OsStr]) -> serde_json::Value {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .args(["build-db", "--json"])
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Every file `build-db --json` lists, in a group or with a reason, in its order.
fn listed_files(json: &serde_json::Value) -> Vec<String> {
    json["groups"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|g| g["files"].as_array().unwrap().clone())
        .map(|f| f["file"].as_str().unwrap().to_string())
        .chain(
            json["unplaced"]
                .as_array()
                .unwrap()
                .iter()
                .map(|u| u["file"].as_str().unwrap().to_string()),
        )
        .collect()
}

fn file_name(p: &Path) -> String {
    p.file_name().unwrap().to_string_lossy().into_owned()
}

/// The folder at `dir` cut by the `steps` rule.
fn steps_folder(dir: &Path) -> motion_atlas::database::FolderDatabase {
    let params = FolderParams {
        rule: Rule::Steps,
        ..FolderParams::default()
    };
    build_folder(&[dir.to_path_buf()], &params, &NoProgress).unwrap()
}

#[test]
fn a_folder_of_two_skeletons_and_a_renamed_third_in_metres_groups_by_skeleton() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let walks = demo_walks(tmp.path());
    let root = tmp.path().join("captures");
    for sub in ["demo", "cmu", "mixamo"] {
        std::fs::create_dir_all(root.join(sub)).unwrap();
    }
    for w in walks.iter().take(3) {
        std::fs::copy(w, root.join("demo").join(file_name(w))).unwrap();
    }
    mixamo_in_metres(&walks[0], &root.join("mixamo/walk_metres.bvh"));
    let cmu = shared.join("mocap/cmu-cgspeed/01_01.bvh");
    std::fs::copy(&cmu, root.join("cmu/01_01.bvh")).unwrap();
    std::fs::write(
        root.join("broken.bvh"),
        "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n}\n",
    )
    .unwrap();

    let folder = build_folder(
        std::slice::from_ref(&root),
        &FolderParams::default(),
        &NoProgress,
    )
    .unwrap();
    let scan = &folder.report.scan;
    let names: Vec<&str> = scan.groups.iter().map(|g| g.name.as_str()).collect();
    assert_eq!(scan.groups.len(), 2, "{names:?}");
    assert_eq!(scan.groups[0].name, "cmu");
    assert_eq!(scan.groups[0].joints, 31);
    // The demo files and the renamed copy span two folders: named by root joint and count.
    let demo = &scan.groups[1];
    assert_eq!(demo.name, format!("{}-{}", demo.root, demo.joints));
    assert_eq!(demo.files.len(), 4, "{:?}", demo.files);
    assert_eq!(demo.units.short_name(), "cm");
    let primitive_names: Vec<&str> = folder
        .db
        .primitives
        .iter()
        .map(|p| p.name.as_str())
        .collect();
    assert_eq!(
        primitive_names,
        ["cmu-clips".to_string(), format!("{}-clips", demo.name)]
    );
    assert_eq!(scan.unplaced.len(), 1);
    assert_eq!(file_name(&scan.unplaced[0].file), "broken.bvh");
    assert!(
        scan.unplaced[0].reason.contains("broken.bvh:5:1"),
        "{}",
        scan.unplaced[0].reason
    );

    // The renamed copy in metres was converted to centimetres: its aligned features equal
    // those of the file it was made from.
    let p = &folder.db.primitives[1];
    let clip_of = |stem: &str| {
        p.clips
            .iter()
            .position(|c| c.source.ends_with(stem))
            .unwrap_or_else(|| panic!("no clip from {stem}"))
    };
    let (a, b) = (
        p.clip_features(clip_of(&file_name(&walks[0]))),
        p.clip_features(clip_of("walk_metres.bvh")),
    );
    let worst = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-3, "converted copy differs by {worst}");

    // The CLI lists every file exactly once, in a group or with a reason.
    let json = build_db_json(&["--no-cache".as_ref(), root.as_os_str()]);
    let mut listed = listed_files(&json);
    listed.sort();
    let mut all: Vec<String> = motion_atlas::fsio::find_bvh_files(&root)
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    all.sort();
    assert_eq!(listed, all);
    assert_eq!(json["groups"][0]["files"][0]["clips"], 1);
}

/// Takes that start from standing, opened as a folder cut into steps: every kind present gets
/// its own primitive (start steps of both stance sides here, and standing).
#[test]
fn opened_takes_that_start_standing_give_start_and_stand_primitives() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    for name in ["NewCaptures10_000.bvh", "LocomotionFlat09_000.bvh"] {
        std::fs::copy(
            shared.join("mocap/pfnn-edinburgh").join(name),
            tmp.path().join(name),
        )
        .unwrap();
    }
    let folder = steps_folder(tmp.path());
    let find = |name: &str| folder.db.primitives.iter().find(|p| p.name == name);
    let names: Vec<&str> = folder
        .db
        .primitives
        .iter()
        .map(|p| p.name.as_str())
        .collect();
    for name in ["walkStart_leftStance", "walkStart_rightStance"] {
        let p = find(name).unwrap_or_else(|| panic!("{name} missing from {names:?}"));
        let steps = p.steps.as_ref().unwrap();
        assert_eq!(
            steps.kinds,
            vec![motion_atlas::motion::StepKind::Start],
            "{name}"
        );
    }
    // Standing is the whole body still: `LocomotionFlat09_000` stands at its start, while
    // `NewCaptures10_000` moves its hands over planted feet, so its rest gives no stand clip.
    let stand = find("stand").unwrap_or_else(|| panic!("stand missing from {names:?}"));
    assert!(
        stand.num_clips() == 1,
        "{} standing clips",
        stand.num_clips()
    );
    assert!(find("walk_leftStance").is_some() && find("walk_rightStance").is_some());
}

#[test]
fn opened_walks_cut_into_steps_split_by_direction() {
    let tmp = tempfile::tempdir().unwrap();
    let walks = demo_walks(tmp.path());
    let root = tmp.path().join("walks");
    std::fs::create_dir_all(&root).unwrap();
    std::fs::copy(&walks[0], root.join("forward.bvh")).unwrap();
    reversed(&walks[0], &root.join("backward.bvh"));
    let folder = steps_folder(&root);
    let names: Vec<&str> = folder
        .db
        .primitives
        .iter()
        .map(|p| p.name.as_str())
        .collect();
    for expected in [
        "walk_leftStance",
        "walk_rightStance",
        "walkBack_leftStance",
        "walkBack_rightStance",
    ] {
        assert!(
            names.contains(&expected),
            "{expected} missing from {names:?}"
        );
    }
    // Standing comes from both takes; every step primitive from one direction.
    for p in folder.db.primitives.iter().filter(|p| p.name != "stand") {
        let back = p.name.starts_with("walkBack");
        for c in &p.clips {
            assert_eq!(
                c.source.ends_with("backward.bvh"),
                back,
                "{} in {}",
                c.name,
                p.name
            );
        }
    }
    // The description it made is a valid database of the same primitives.
    let text = folder.config.to_toml().unwrap();
    let again =
        motion_atlas::database::DatabaseConfig::from_str(&text, Path::new("x.toml")).unwrap();
    assert_eq!(again.primitives.len(), folder.db.primitives.len());
}

#[test]
fn the_shared_captures_build_as_a_folder_with_every_file_listed_once() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let cache = tempfile::tempdir().unwrap();
    let mocap = shared.join("mocap");
    let json = build_db_json(&[
        "--cache-dir".as_ref(),
        cache.path().as_os_str(),
        mocap.as_os_str(),
    ]);
    let groups = json["groups"].as_array().unwrap();
    let mut listed = listed_files(&json);
    let count = listed.len();
    listed.sort();
    listed.dedup();
    assert_eq!(listed.len(), count, "a file is listed twice");
    assert_eq!(count, common::shared_bvh_files(&shared).len());
    // One group per skeleton: the 21-joint Bandai rig (dataset 1 and 2 together) and the
    // CMU-family rigs under one name-mapped group.
    let find = |name: &str| groups.iter().find(|g| g["name"] == name);
    let bandai = find("bandai-namco").expect("a bandai-namco group");
    assert_eq!(bandai["files"].as_array().unwrap().len(), 113);
    let cmu = groups
        .iter()
        .find(|g| g["joints"] == 31 && g["root"] == "Hips")
        .expect("a CMU group");
    let cmu_files: Vec<&str> = cmu["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["file"].as_str().unwrap())
        .collect();
    for source in ["cmu-bvh11", "cmu-cgspeed", "xia-style", "pfnn-edinburgh"] {
        assert!(
            cmu_files.iter().any(|f| f.contains(source)),
            "{source} not in the CMU group: {cmu_files:?}"
        );
    }
    for u in json["unplaced"].as_array().unwrap() {
        assert!(!u["reason"].as_str().unwrap().is_empty());
    }
}

#[test]
fn build_db_rule_applies_to_folders_only() {
    let tmp = tempfile::tempdir().unwrap();
    let toml = motion_atlas::demo::write_demo_database(&tmp.path().join("demo")).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .args(["build-db", "--rule", "steps", "--no-cache"])
        .arg(&toml)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--rule applies to folders"), "{err}");
}

#[test]
fn a_joint_name_table_in_the_database_lets_renamed_rigs_share_a_primitive() {
    let tmp = tempfile::tempdir().unwrap();
    let walks = demo_walks(tmp.path());
    let root = tmp.path().join("rigs");
    std::fs::create_dir_all(&root).unwrap();
    std::fs::copy(&walks[0], root.join("a.bvh")).unwrap();
    let mut bvh = Bvh::from_path(&walks[1]).unwrap();
    let spine = bvh.nodes.iter().position(|n| n.name == "Spine").unwrap();
    bvh.nodes[spine].name = "Torso".into();
    std::fs::write(root.join("b.bvh"), bvh.to_bvh_string()).unwrap();
    let text = |table: &str| {
        format!(
            "name = \"rigs\"\n{table}\n[[primitive]]\nname = \"walk\"\nfiles = [\"*.bvh\"]\nrule = \"whole\"\n"
        )
    };
    let build = |t: &str| {
        let path = root.join("rigs.toml");
        std::fs::write(&path, t).unwrap();
        let config = motion_atlas::database::DatabaseConfig::from_path(&path).unwrap();
        motion_atlas::database::build_database(&config, &NoProgress)
    };
    let err = build(&text("")).expect_err("different names are two skeletons");
    assert!(err.to_string().contains("`Torso`"), "{err}");
    let db = build(&text("\n[joint_names]\nTorso = \"Spine\"\n")).unwrap();
    assert_eq!(db.primitives[0].num_clips(), 2);
}

/// A take at `every`-th frame of `source` (plain decimation: the frame time grows by `every`).
fn decimated(source: &Path, out: &Path, every: usize) {
    let mut bvh = motion_atlas::bvh::Bvh::from_path(source).unwrap();
    let c = bvh.num_channels;
    let frames: Vec<usize> = (0..bvh.frames).step_by(every).collect();
    bvh.values = frames
        .iter()
        .flat_map(|&f| bvh.values[f * c..(f + 1) * c].to_vec())
        .collect();
    bvh.frames = frames.len();
    bvh.frame_time *= every as f64;
    std::fs::write(out, bvh.to_bvh_string()).unwrap();
}

#[test]
fn one_take_at_120_and_at_30_fps_gives_steps_of_one_duration_in_one_primitive() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let source = shared.join("mocap/pfnn-edinburgh/NewCaptures10_000.bvh");
    std::fs::copy(&source, tmp.path().join("a_120fps.bvh")).unwrap();
    decimated(&source, &tmp.path().join("b_30fps.bvh"), 4);
    let folder = steps_folder(tmp.path());
    assert_eq!(folder.report.scan.groups.len(), 1, "one skeleton group");
    let group = &folder.report.scan.groups[0];
    let rates: Vec<i64> = group.file_fps.iter().map(|f| f.round() as i64).collect();
    assert_eq!(rates, [120, 30]);
    assert!(
        (group.fps - 120.0).abs() < 0.01,
        "the group's rate {}",
        group.fps
    );
    let p = folder
        .db
        .primitives
        .iter()
        .find(|p| p.name == "walk_leftStance")
        .expect("walk_leftStance");
    assert!((1.0 / p.frame_time - 120.0).abs() < 0.01);
    let (a, b): (Vec<_>, Vec<_>) = p.clips.iter().partition(|c| c.source.contains("a_120fps"));
    assert!(
        a.len() >= 5 && b.len() >= 5,
        "{} and {} clips",
        a.len(),
        b.len()
    );
    let seconds = |frames: usize| frames as f64 * p.frame_time;
    let frame_30 = 1.0 / 30.0;
    let mut matched = 0;
    let mut worst: f64 = 0.0;
    for cb in &b {
        let Some(ca) = a
            .iter()
            .min_by_key(|ca| ca.start.abs_diff(cb.start))
            .filter(|ca| seconds(ca.start.abs_diff(cb.start)) <= frame_30)
        else {
            continue;
        };
        matched += 1;
        worst = worst.max((seconds(ca.end - ca.start) - seconds(cb.end - cb.start)).abs());
    }
    eprintln!(
        "{matched} of {} steps of the 30 fps copy start within a frame of the 120 fps take's; \
         largest duration difference {:.4} s",
        b.len(),
        worst
    );
    assert!(
        matched * 10 >= b.len() * 9,
        "{matched} of {} steps matched",
        b.len()
    );
    assert!(worst <= frame_30 + 1e-9, "durations differ by {worst} s");
}
