//! Retargeting (`motion-atlas retarget`) of a real Bandai walk onto four other rigs: the CMU
//! 31-joint skeleton, the iClone `CC_Base_` rig, the pymo rig, and a Mixamo-named rig in an
//! A-pose with other proportions (built here from the pymo one). Every figure is measured on
//! the written file, with joint tables written out per rig here (not the library's matching).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::DVec3;
use motion_atlas::analysis::{FootSkate, SkateParams, foot_skate};
use motion_atlas::bvh::{Bvh, write_bvh};
use motion_atlas::motion::{Pose, Take};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_motion-atlas")
}

/// The joints of one rig that the checks compare: hips, then per side (left, right) hip,
/// knee, ankle, upper arm, elbow, wrist.
struct Joints {
    hips: &'static str,
    limbs: [[String; 6]; 2],
}

/// A rig's [`Joints`]: the hips, the base names of hip, knee, ankle, upper arm, elbow and wrist,
/// and how a side is written (`{n}` the base, `{Side}` Left / Right, `{s}` L / R).
fn joints(hips: &'static str, bases: [&str; 6], sided: &str) -> Joints {
    let side = |s: &str| {
        let long = if s == "L" { "Left" } else { "Right" };
        bases.map(|n| {
            sided
                .replace("{n}", n)
                .replace("{Side}", long)
                .replace("{s}", s)
        })
    };
    Joints {
        hips,
        limbs: [side("L"), side("R")],
    }
}

fn bandai() -> Joints {
    let bases = [
        "UpperLeg", "LowerLeg", "Foot", "UpperArm", "LowerArm", "Hand",
    ];
    joints("Hips", bases, "{n}_{s}")
}

fn cmu() -> Joints {
    let bases = ["Hip", "Knee", "Ankle", "Shoulder", "Elbow", "Wrist"];
    joints("Hips", bases, "{Side}{n}")
}

fn iclone() -> Joints {
    let bases = ["Thigh", "Calf", "Foot", "Upperarm", "Forearm", "Hand"];
    joints("CC_Base_Hip", bases, "CC_Base_{s}_{n}")
}

/// The pymo rig's limb names (Mixamo's without the `mixamorig:` prefix), written as `sided`.
fn canonical(hips: &'static str, sided: &str) -> Joints {
    let bases = ["UpLeg", "Leg", "Foot", "Arm", "ForeArm", "Hand"];
    joints(hips, bases, sided)
}

/// A Mixamo-named rig from the pymo one: `mixamorig:` names, the arms lowered 45° into an
/// A-pose, the legs 15 % longer and the spine 10 % shorter; one frame of zero motion.
fn mixamo_rig(pymo: &Path, out: &Path) {
    let mut bvh = Bvh::from_path(pymo).unwrap();
    let nodes = bvh.nodes.clone();
    let under = |i: usize, name: &str| {
        let mut j = Some(i);
        while let Some(x) = j {
            if nodes[x].name == name {
                return true;
            }
            j = nodes[x].parent;
        }
        false
    };
    for (i, node) in bvh.nodes.iter_mut().enumerate() {
        let o = DVec3::from_array(node.offset);
        let turned = if under(i, "LeftForeArm") {
            glam::DQuat::from_rotation_z(-std::f64::consts::FRAC_PI_4) * o
        } else if under(i, "RightForeArm") {
            glam::DQuat::from_rotation_z(std::f64::consts::FRAC_PI_4) * o
        } else if under(i, "LeftUpLeg") || under(i, "RightUpLeg") {
            o * 1.15
        } else if node.parent.is_some() && !under(i, "LeftShoulder") && !under(i, "RightShoulder") {
            o * 0.9
        } else {
            o
        };
        node.offset = turned.to_array();
        if node.kind != motion_atlas::bvh::NodeKind::EndSite {
            node.name = format!("mixamorig:{}", node.name);
        }
    }
    bvh.frames = 1;
    bvh.values = vec![0.0; bvh.num_channels];
    let mut bytes = Vec::new();
    write_bvh(&bvh, &mut bytes).unwrap();
    std::fs::write(out, bytes).unwrap();
}

use common::{ground_path, joint_named as index, read_take as read};

/// World positions (cm) of every joint on every frame.
fn positions(take: &Take) -> Vec<Vec<DVec3>> {
    let cm = take.skeleton.units.cm_per_unit().unwrap();
    let mut pose = Pose::new(&take.skeleton);
    (0..take.num_frames())
        .map(|f| {
            pose.compute(take, f);
            pose.positions.iter().map(|p| *p * cm).collect()
        })
        .collect()
}

/// The lowest point (cm) of the foot below `ankle` (joints and End Sites) on every frame.
fn soles(take: &Take, ankle: usize) -> Vec<f64> {
    let sk = &take.skeleton;
    let cm = sk.units.cm_per_unit().unwrap();
    let mut below = vec![ankle];
    for (j, joint) in sk.joints.iter().enumerate() {
        if joint.parent.is_some_and(|p| below.contains(&p)) {
            below.push(j);
        }
    }
    let mut pose = Pose::new(sk);
    (0..take.num_frames())
        .map(|f| {
            pose.compute(take, f);
            let ends = pose.end_site_positions(sk);
            let tips = sk
                .end_sites
                .iter()
                .zip(&ends)
                .filter(|(e, _)| below.contains(&e.parent))
                .map(|(_, p)| p.y);
            below
                .iter()
                .map(|&j| pose.positions[j].y)
                .chain(tips)
                .fold(f64::INFINITY, f64::min)
                * cm
        })
        .collect()
}

fn leg_length(take: &Take, j: &Joints) -> f64 {
    let cm = take.skeleton.units.cm_per_unit().unwrap();
    j.limbs
        .iter()
        .map(|l| {
            let bone = |n: &str| take.skeleton.joints[index(take, n)].bone.length();
            bone(&l[1]) + bone(&l[2])
        })
        .sum::<f64>()
        / 2.0
        * cm
}

fn skate(take: &Take, j: &Joints) -> FootSkate {
    let cm = take.skeleton.units.cm_per_unit().unwrap();
    let p = positions(take);
    let mut total = FootSkate::default();
    // Measured in file units, reported in centimetres.
    for l in &j.limbs {
        let a = index(take, &l[2]);
        let track: Vec<DVec3> = p.iter().map(|f| f[a] / cm).collect();
        total.add(foot_skate(
            &track,
            take.skeleton.up,
            1.0 / take.frame_time,
            &SkateParams::from_cm_per_unit(cm),
        ));
    }
    total
}

struct Figures {
    slide: [f64; 2],
    fast: [f64; 2],
    floor_error: f64,
    path_error: f64,
    worst_limb_deg: f64,
}

/// Retargets `source` onto `character` and measures the written file.
fn check(source: &Path, sj: &Joints, character: &Path, tj: &Joints, out: &Path) -> Figures {
    let run = Command::new(bin())
        .arg("retarget")
        .arg(source)
        .arg("--to")
        .arg(character)
        .arg("--out")
        .arg(out)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let (src, res, rig) = (read(source), read(out), read(character));
    assert_eq!(res.num_frames(), src.num_frames());
    // Bone lengths of the written file: the character's offsets.
    assert_eq!(res.skeleton.num_joints(), rig.skeleton.num_joints());
    for (a, b) in res.skeleton.joints.iter().zip(&rig.skeleton.joints) {
        assert_eq!(a.name, b.name);
        assert!(
            (a.bone - b.bone).length() < 1e-3 * (1.0 + b.bone.length()),
            "{}: bone {:?} in the file, {:?} in the character",
            a.name,
            a.bone,
            b.bone
        );
    }
    let (ps, pt) = (positions(&src), positions(&res));
    // The root's ground path: the source's scaled by the leg-length ratio.
    let k = leg_length(&rig, tj) / leg_length(&src, sj);
    assert!(
        (json["scale"].as_f64().unwrap() - k).abs() < 1e-6 * k,
        "scale {} vs {k}",
        json["scale"]
    );
    let (ls, lt) = (
        ground_path(&ps, index(&src, sj.hips)),
        ground_path(&pt, index(&res, tj.hips)),
    );
    let path_error = (lt - k * ls).abs() / (k * ls);
    // Limb directions.
    let mut worst_limb_deg: f64 = 0.0;
    for side in 0..2 {
        for (a, b) in [(0, 1), (1, 2), (3, 4), (4, 5)] {
            let (sa, sb) = (
                index(&src, &sj.limbs[side][a]),
                index(&src, &sj.limbs[side][b]),
            );
            let (ta, tb) = (
                index(&res, &tj.limbs[side][a]),
                index(&res, &tj.limbs[side][b]),
            );
            let mean = ps
                .iter()
                .zip(&pt)
                .map(|(s, t)| (s[sb] - s[sa]).angle_between(t[tb] - t[ta]).to_degrees())
                .sum::<f64>()
                / ps.len() as f64;
            worst_limb_deg = worst_limb_deg.max(mean);
        }
    }
    // Feet on the floor: where a source foot is on its floor, the character's is on its floor
    // (the source's scaled).
    let mut floor_error: f64 = 0.0;
    let ankle = |t: &Take, j: &Joints, side: usize| index(t, &j.limbs[side][2]);
    let source_soles = [
        soles(&src, ankle(&src, sj, 0)),
        soles(&src, ankle(&src, sj, 1)),
    ];
    let floor_s = source_soles
        .iter()
        .flatten()
        .fold(f64::INFINITY, |a, b| a.min(*b));
    let floor_t = floor_s * k;
    for (side, source_side) in source_soles.iter().enumerate() {
        let target = soles(&res, ankle(&res, tj, side));
        let on: Vec<f64> = source_side
            .iter()
            .zip(&target)
            .filter(|(s, _)| **s < floor_s + 1.0)
            .map(|(_, t)| (t - floor_t).abs())
            .collect();
        assert!(on.len() > 50, "{} contact frames", on.len());
        floor_error = floor_error.max(on.iter().sum::<f64>() / on.len() as f64);
    }
    let (s0, s1) = (skate(&src, sj), skate(&res, tj));
    let cm = |t: &Take| t.skeleton.units.cm_per_unit().unwrap();
    Figures {
        slide: [s0.mean_slide() * cm(&src), s1.mean_slide() * cm(&res)],
        fast: [s0.fast_share(), s1.fast_share()],
        floor_error,
        path_error,
        worst_limb_deg,
    }
}

#[test]
fn a_bandai_walk_retargets_onto_four_rigs() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let mocap = shared.join("mocap");
    let dir = tempfile::tempdir().unwrap();
    let source = mocap.join("bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh");
    let pymo = mocap.join("pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh");
    let mixamo: PathBuf = dir.path().join("mixamo.bvh");
    mixamo_rig(&pymo, &mixamo);
    let rigs: [(&str, PathBuf, Joints); 4] = [
        ("cmu", mocap.join("cmu-bvh11/131_01.bvh"), cmu()),
        ("iclone", mocap.join("cmu-iclone/002_01.bvh"), iclone()),
        ("pymo", pymo.clone(), canonical("Hips", "{Side}{n}")),
        (
            "mixamo",
            mixamo,
            canonical("mixamorig:Hips", "mixamorig:{Side}{n}"),
        ),
    ];
    let mut outs = Vec::new();
    for (name, rig, tj) in &rigs {
        let out = dir.path().join(format!("{name}.bvh"));
        let f = check(&source, &bandai(), rig, tj, &out);
        eprintln!(
            "{name}: slide {:.3} → {:.3} cm/contact frame, fast {:.3} → {:.3}, floor error {:.2} cm, \
             ground path {:.3} % off, worst limb {:.2}°",
            f.slide[0],
            f.slide[1],
            f.fast[0],
            f.fast[1],
            f.floor_error,
            100.0 * f.path_error,
            f.worst_limb_deg
        );
        assert!(f.slide[1] <= 1.2 * f.slide[0], "{name}: slide");
        assert!(f.fast[1] <= 2.0 * f.fast[0], "{name}: fast contact frames");
        assert!(f.floor_error <= 1.0, "{name}: feet off the floor");
        assert!(f.path_error <= 0.01, "{name}: ground path");
        assert!(f.worst_limb_deg <= 5.0, "{name}: limb directions");
        outs.push(out);
    }
    let args: Vec<&std::ffi::OsStr> = outs.iter().map(|p| p.as_os_str()).collect();
    if let Some(report) = common::run_python_check("check_bvh.py", &args, &["bvhio"]) {
        let report: serde_json::Value = serde_json::from_str(&report).unwrap();
        for out in &outs {
            let r = &report[out.to_str().unwrap()];
            assert_eq!(
                r["frames"].as_u64().unwrap() as usize,
                read(out).num_frames()
            );
            // bvhio's bones keep the character's lengths on every frame.
            let error = r["bone_length_error"].as_f64().unwrap();
            assert!(
                error < 1e-3,
                "{}: bone lengths off by {error}",
                out.display()
            );
        }
    }
}

#[test]
fn retarget_rejects_bad_characters_maps_and_rates_and_leaves_no_file() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let mocap = shared.join("mocap");
    let source = mocap.join("bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh");
    let cmu = mocap.join("cmu-bvh11/131_01.bvh");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.bvh");
    let fail = |to: &Path, extra: &[&str], expected: &str| {
        let run = Command::new(bin())
            .arg("retarget")
            .arg(&source)
            .arg("--to")
            .arg(to)
            .arg("--out")
            .arg(&out)
            .args(extra)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success(), "{extra:?} should fail");
        assert!(stderr.contains(expected), "{extra:?}: {stderr}");
        assert!(!out.exists(), "{extra:?} left a file");
    };
    // A rig without legs: an arm only.
    let arm = dir.path().join("arm.bvh");
    std::fs::write(
        &arm,
        "HIERARCHY\nROOT Chest\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n \
         JOINT LeftArm\n {\n  OFFSET 15 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  JOINT LeftForeArm\n  {\n   \
         OFFSET 28 0 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n   End Site\n   {\n    OFFSET 25 0 0\n   }\n  }\n }\n}\n\
         MOTION\nFrames: 1\nFrame Time: 0.033333\n0 0 0 0 0 0 0 0 0 0 0 0\n",
    )
    .unwrap();
    fail(
        &arm,
        &["--units", "cm"],
        "no left leg: looked for a joint named with `foot` or `ankle`",
    );
    fail(&arm, &["--units", "cm"], "LeftArm");
    // A tiny rig (0.05 file units tall): its units cannot be guessed.
    let tiny = dir.path().join("tiny.bvh");
    let mut bvh = Bvh::from_path(&cmu).unwrap();
    for n in &mut bvh.nodes {
        n.offset = n.offset.map(|v| v * 0.001);
    }
    bvh.frames = 1;
    bvh.values.truncate(bvh.num_channels);
    bvh.values.iter_mut().take(3).for_each(|v| *v = 0.0);
    std::fs::write(&tiny, bvh.to_bvh_string()).unwrap();
    fail(&tiny, &[], "the character's units are unknown");
    fail(
        &tiny,
        &["--units", "furlongs"],
        "--units furlongs: expected m, cm, mm, in or cmu",
    );
    // A joint table naming a joint the character does not have, on its line 3.
    let map = dir.path().join("map.toml");
    std::fs::write(
        &map,
        "[joints]\nUpperLeg_L = \"LeftHip\"\nLowerLeg_L = \"LeftShin\"\n",
    )
    .unwrap();
    fail(
        &cmu,
        &["--map", map.to_str().unwrap()],
        "map.toml: line 3: the character has no joint `LeftShin`",
    );
    std::fs::write(&map, "[joints]\nUpperLeg_L = 3\n").unwrap();
    fail(&cmu, &["--map", map.to_str().unwrap()], "map.toml: line 2:");
    fail(&cmu, &["--fps", "0"], "--fps 0: expected a positive number");
    let png = dir.path().join("out.png");
    let run = Command::new(bin())
        .arg("retarget")
        .arg(&source)
        .arg("--to")
        .arg(&cmu)
        .arg("--out")
        .arg(&png)
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&run.stderr).contains("expected a .bvh or .glb output"));
    assert!(!png.exists());
    // With the units given, the tiny rig works; and a table that renames a landmark is used.
    std::fs::write(&map, "[joints]\nUpperLeg_L = \"LeftHip\"\n").unwrap();
    let run = Command::new(bin())
        .arg("retarget")
        .arg(&source)
        .arg("--to")
        .arg(&tiny)
        .arg("--units")
        .arg("mm")
        .arg("--map")
        .arg(&map)
        .arg("--out")
        .arg(&out)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert!(
        json["map"]
            .as_array()
            .unwrap()
            .iter()
            .any(|p| p["source"] == "UpperLeg_L" && p["target"] == "LeftHip")
    );
}
