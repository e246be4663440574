//! The BVH layer on every real capture in `../shared/mocap`: parsing, golden positions from an
//! independent implementation, and read → write → read round trips.

mod common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use motion_atlas::bvh::Bvh;
use motion_atlas::motion::{Pose, RotationOrder, Take};

fn load(path: &Path) -> (Bvh, Take) {
    let bvh = Bvh::from_path(path).unwrap_or_else(|e| panic!("{e}"));
    let take = Take::from_bvh(&bvh).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (bvh, take)
}

#[test]
fn every_shared_file_parses() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let files = common::shared_bvh_files(&shared);
    assert!(files.len() >= 156, "found only {} BVH files", files.len());
    for path in &files {
        let (bvh, take) = load(path);
        assert_eq!(take.num_frames(), bvh.num_frames());
        assert!(bvh.num_frames() >= 1, "{}", path.display());
        // Every file but a rigid object (one joint) has a body with extent.
        let h = take.skeleton.height;
        assert!(
            h.is_finite() && (h > 0.0 || take.skeleton.num_joints() == 1),
            "{}",
            path.display()
        );
    }
}

/// Golden CSVs: `frame,joint,x,y,z` computed by an independent implementation.
#[test]
fn positions_match_golden_files() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let files = common::shared_bvh_files(&shared);
    let by_stem: HashMap<String, PathBuf> = files
        .iter()
        .map(|p| {
            (
                p.file_stem().unwrap().to_string_lossy().into_owned(),
                p.clone(),
            )
        })
        .collect();
    let mut goldens: Vec<PathBuf> = std::fs::read_dir(shared.join("golden"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().ends_with(".positions.csv"))
        .collect();
    goldens.sort();
    assert!(!goldens.is_empty());
    for golden in &goldens {
        let name = golden.file_name().unwrap().to_string_lossy();
        let stem = name.trim_end_matches(".positions.csv");
        let bvh_path = by_stem
            .get(stem)
            .unwrap_or_else(|| panic!("no BVH named {stem}.bvh under shared/mocap"));
        let (_, take) = load(bvh_path);
        let tol = 1e-6 * take.skeleton.height;
        let text = std::fs::read_to_string(golden).unwrap();
        let mut pose = Pose::new(&take.skeleton);
        let mut current = usize::MAX;
        let mut rows = 0;
        for line in text.lines().skip(1) {
            let cols: Vec<&str> = line.split(',').collect();
            let frame: usize = cols[0].parse().unwrap();
            let joint = cols[1];
            let expected: Vec<f64> = cols[2..5].iter().map(|v| v.parse().unwrap()).collect();
            if frame != current {
                pose.compute(&take, frame);
                current = frame;
            }
            let j = take
                .skeleton
                .joint_index(joint)
                .unwrap_or_else(|| panic!("{stem}: no joint {joint}"));
            let got = pose.positions[j];
            for k in 0..3 {
                // The golden values are rounded to 6 decimals.
                let diff = (got[k] - expected[k]).abs();
                assert!(
                    diff <= tol.max(5.0000001e-7),
                    "{stem} frame {frame} joint {joint} axis {k}: {} vs {} (diff {diff}, tol {tol})",
                    got[k],
                    expected[k]
                );
            }
            rows += 1;
        }
        assert!(rows > 0, "{stem}: empty golden file");
    }
}

fn max_position_difference(a: &Take, b: &Take) -> f64 {
    let mut pa = Pose::new(&a.skeleton);
    let mut pb = Pose::new(&b.skeleton);
    let mut worst: f64 = 0.0;
    for f in 0..a.num_frames() {
        pa.compute(a, f);
        pb.compute(b, f);
        let ea = pa.end_site_positions(&a.skeleton);
        let eb = pb.end_site_positions(&b.skeleton);
        for (x, y) in pa
            .positions
            .iter()
            .chain(&ea)
            .zip(pb.positions.iter().chain(&eb))
        {
            worst = worst.max((*x - *y).length());
        }
    }
    worst
}

#[test]
fn round_trip_every_shared_file() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    for path in common::shared_bvh_files(&shared) {
        let (bvh, take) = load(&path);
        let text = bvh.to_bvh_string();
        let again = Bvh::parse(text.as_bytes())
            .unwrap_or_else(|e| panic!("{}: written file does not parse: {e}", path.display()));
        assert_eq!(again.nodes.len(), bvh.nodes.len());
        for (a, b) in bvh.nodes.iter().zip(&again.nodes) {
            assert_eq!((&a.name, a.kind, a.parent), (&b.name, b.kind, b.parent));
            assert_eq!(a.channels, b.channels);
            assert_eq!(a.offset, b.offset);
        }
        assert_eq!(again.num_frames(), bvh.num_frames());
        for (x, y) in bvh.values.iter().zip(&again.values) {
            assert!(
                (x - y).abs() <= 1e-6 * x.abs().max(1e-300),
                "{}",
                path.display()
            );
        }
        let take2 = Take::from_bvh(&again).unwrap();
        let worst = max_position_difference(&take, &take2);
        assert!(
            worst <= 1e-6 * take.skeleton.height,
            "{}: positions differ by {worst}",
            path.display()
        );
    }
}

/// Writing from quaternions (one rotation order for all joints) keeps every position.
#[test]
fn quaternion_round_trip_keeps_positions() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let picks = [
        "cmu-bvh11/131_01.bvh",
        "bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh",
        "cmu-iclone/002_01.bvh",
        "dfki-anim-utils/custom_skeleton_walk_example.bvh",
        "manipnet/cup1/rightHand.bvh",
        "fairmotion-synthetic/sinusoidal.bvh",
    ];
    for pick in picks {
        let (_, take) = load(&shared.join("mocap").join(pick));
        for order in [RotationOrder::ZXY, RotationOrder::XYZ] {
            let written = take.to_bvh(order).to_bvh_string();
            let again = Take::from_bvh(&Bvh::parse(written.as_bytes()).unwrap()).unwrap();
            assert!(
                again.skeleton.same_structure(&take.skeleton, 1e-12),
                "{pick}"
            );
            let worst = max_position_difference(&take, &again);
            assert!(
                worst <= 1e-6 * take.skeleton.height,
                "{pick} {order:?}: positions differ by {worst}"
            );
        }
    }
}

#[test]
fn units_and_up_axis_guesses() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    use motion_atlas::motion::{Units, UpAxis};
    let cases = [
        ("cmu-bvh11/scaled_131_01.bvh", Units::Metres, UpAxis::Y),
        ("cmu-bvh11/131_01.bvh", Units::CmuUnits, UpAxis::Y),
        (
            "bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh",
            Units::Centimetres,
            UpAxis::Y,
        ),
        (
            "pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh",
            Units::Inches,
            UpAxis::Y,
        ),
        ("cmu-iclone/007_03.bvh", Units::Centimetres, UpAxis::Y),
        (
            "bvhfiles-jl/Example_alaska_dynamicus.bvh",
            Units::CmuUnits,
            UpAxis::Z,
        ),
    ];
    for (file, units, up) in cases {
        let (_, take) = load(&shared.join("mocap").join(file));
        assert_eq!(
            (take.skeleton.units, take.skeleton.up),
            (units, up),
            "{file}"
        );
    }
}
