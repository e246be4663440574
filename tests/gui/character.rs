//! The animator's own character: a walk shown on a Mixamo rig and every export on it.

use super::*;

/// A Mixamo-named character in a T-pose with longer legs than the demo's (cm).
fn mixamo_character(path: &std::path::Path) {
    let mut text = String::from("HIERARCHY\n");
    let mut channels = 6;
    let joint = |text: &mut String, depth: usize, name: &str, o: [f64; 3]| {
        let pad = " ".repeat(depth);
        text.push_str(&format!(
            "{pad}JOINT mixamorig:{name}\n{pad}{{\n{pad} OFFSET {} {} {}\n{pad} CHANNELS 3 Zrotation Xrotation Yrotation\n",
            o[0], o[1], o[2]
        ));
    };
    let close = |text: &mut String, depth: usize, tip: Option<[f64; 3]>| {
        let pad = " ".repeat(depth);
        if let Some(t) = tip {
            text.push_str(&format!(
                "{pad} End Site\n{pad} {{\n{pad}  OFFSET {} {} {}\n{pad} }}\n",
                t[0], t[1], t[2]
            ));
        }
        text.push_str(&format!("{pad}}}\n"));
    };
    text.push_str("ROOT mixamorig:Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n");
    joint(&mut text, 1, "Spine", [0.0, 12.0, 0.0]);
    joint(&mut text, 2, "Spine1", [0.0, 14.0, 0.0]);
    joint(&mut text, 3, "Neck", [0.0, 22.0, 0.0]);
    joint(&mut text, 4, "Head", [0.0, 9.0, 1.0]);
    close(&mut text, 4, Some([0.0, 16.0, 0.0]));
    close(&mut text, 3, None);
    channels += 12;
    for (side, x) in [("Left", 1.0), ("Right", -1.0)] {
        joint(
            &mut text,
            3,
            &format!("{side}Shoulder"),
            [5.0 * x, 17.0, 0.0],
        );
        joint(&mut text, 4, &format!("{side}Arm"), [12.0 * x, 0.0, 0.0]);
        joint(
            &mut text,
            5,
            &format!("{side}ForeArm"),
            [28.0 * x, 0.0, 0.0],
        );
        joint(&mut text, 6, &format!("{side}Hand"), [25.0 * x, 0.0, 0.0]);
        close(&mut text, 6, Some([18.0 * x, 0.0, 0.0]));
        close(&mut text, 5, None);
        close(&mut text, 4, None);
        close(&mut text, 3, None);
        channels += 12;
    }
    close(&mut text, 2, None);
    close(&mut text, 1, None);
    for (side, x) in [("Left", 1.0), ("Right", -1.0)] {
        joint(&mut text, 1, &format!("{side}UpLeg"), [10.0 * x, -4.0, 0.0]);
        joint(&mut text, 2, &format!("{side}Leg"), [0.0, -50.0, 0.0]);
        joint(&mut text, 3, &format!("{side}Foot"), [0.0, -48.0, 0.0]);
        joint(&mut text, 4, &format!("{side}ToeBase"), [0.0, -7.0, 13.0]);
        close(&mut text, 4, Some([0.0, 0.0, 8.0]));
        close(&mut text, 3, None);
        close(&mut text, 2, None);
        close(&mut text, 1, None);
        channels += 12;
    }
    text.push_str("}\nMOTION\nFrames: 1\nFrame Time: 0.033333\n");
    text.push_str(&vec!["0"; channels].join(" "));
    text.push('\n');
    std::fs::write(path, text).unwrap();
}

#[test]
fn a_character_shows_the_walk_on_its_rig_and_every_export_is_on_it() {
    let dir = tempfile::tempdir().unwrap();
    let rig = dir.path().join("mixamo.bvh");
    mixamo_character(&rig);
    let mut h = demo_on_the_walk_tab();
    h.step();
    h.state_mut()
        .state
        .apply(Command::LoadCharacter(rig.clone()));
    step_until(&mut h, "the character", |a| {
        a.state.files().character().is_some()
    });
    let joints = h
        .state()
        .state
        .files()
        .character()
        .unwrap()
        .1
        .skeleton
        .num_joints();
    assert_eq!(joints, 21);
    h.state_mut().state.apply(Command::SetWaypoints(vec![
        glam::DVec3::ZERO,
        glam::DVec3::new(0.0, 0.0, 300.0),
    ]));
    h.get_by_label("Synthesize scene").click();
    step_until(&mut h, "the walk", |a| {
        a.state.walk().running().is_none() && a.state.walk().result().is_some()
    });
    step_until(&mut h, "the walk on the character", |a| {
        !a.state.scene().pending()
            && a.state.scene().shown().actors.first().is_some_and(|x| {
                x.label.starts_with("walk") && x.label.ends_with("on the character")
            })
    });
    let scene = h.state().state.scene().shown();
    assert_eq!(scene.skeleton.as_ref().unwrap().num_joints(), joints);
    assert!(!scene.footprints.is_empty(), "the walk's footprints stay");
    // The walk exported as glTF is on the character.
    let glb = dir.path().join("walk.glb");
    h.state_mut().state.apply(Command::ExportWalk(glb.clone()));
    step_until(&mut h, "the export", |a| {
        a.state.files().running().is_none()
    });
    assert!(glb.exists(), "{:?}", h.state().state.log().messages);
    let poses = common::GlbPoses::read(&glb);
    assert_eq!(poses.names.len(), joints);
    assert!(poses.names.iter().all(|n| n.starts_with("mixamorig:")));
    common::assert_valid_gltf(&[&glb]);
    // Cleared, exports are on the demo's skeleton again.
    h.state_mut().state.apply(Command::ClearCharacter);
    let bvh = dir.path().join("walk.bvh");
    h.state_mut().state.apply(Command::ExportWalk(bvh.clone()));
    step_until(&mut h, "the export", |a| {
        a.state.files().running().is_none()
    });
    let take =
        motion_atlas::motion::Take::from_bvh(&motion_atlas::bvh::Bvh::from_path(&bvh).unwrap())
            .unwrap();
    assert_eq!(take.skeleton.joints[0].name, "Hips");
}

/// The largest distance of a skinned box's vertex from the bone it was made around (the
/// segment from its joint to one of that joint's children), in stage units.
fn farthest_from_its_bone(
    skeleton: &motion_atlas::motion::Skeleton,
    pose: &[glam::DVec3],
    draw: &motion_atlas::app::viewport::batch::SkinDraw,
) -> f64 {
    use glam::{DVec3, Mat4, Vec3, Vec4};
    let mesh = &draw.mesh;
    let mut worst: f64 = 0.0;
    for (i, p) in mesh.positions.iter().enumerate() {
        // Linear blend skinning on the CPU with the frame's joint matrices.
        let v = Vec4::from((Vec3::from_array(*p), 1.0));
        let skinned: Vec3 = (0..4)
            .map(|k| {
                let j = mesh.joints[i][k] as usize;
                (Mat4::from_cols_array(&draw.joints[j]) * v).truncate() * mesh.weights[i][k]
            })
            .sum();
        let s = skinned.as_dvec3();
        let joint = mesh.joints[i][0] as usize;
        let distance = |c: usize| {
            let (a, b) = (pose[joint], pose[c]);
            let t = ((s - a).dot(b - a) / (b - a).length_squared().max(1e-12)).clamp(0.0, 1.0);
            s.distance(a + (b - a) * t)
        };
        let nearest = (0..skeleton.num_joints())
            .filter(|&c| skeleton.joints[c].parent == Some(joint))
            .map(distance)
            .fold(f64::INFINITY, f64::min);
        worst = worst.max(if nearest.is_finite() {
            nearest
        } else {
            s.distance(DVec3::ZERO)
        });
    }
    worst
}

#[test]
fn a_gltf_character_plays_its_skinned_mesh_and_exports_its_own_body() {
    use motion_atlas::app::state::{BodyShown, DrawOptions};
    use motion_atlas::app::viewport::batch::{FrameBatch, build};
    let dir = tempfile::tempdir().unwrap();
    // Unity names, an A-pose authored in cm and Z-up under a 0.01-scaled, turned armature.
    let (_, unity) = common::characters::characters().remove(3);
    let rig = dir.path().join("unity.glb");
    let vertices = common::characters::write_rig(&unity, &rig, false);
    let mut h = demo_on_the_walk_tab();
    h.step();
    h.state_mut()
        .state
        .apply(Command::LoadCharacter(rig.clone()));
    step_until(&mut h, "the character", |a| {
        a.state.files().character().is_some()
    });
    // The selected clip plays on the character's mesh too.
    h.state_mut().state.apply(Command::SelectClips(vec![0]));
    step_until(&mut h, "the clip on the character", |a| {
        !a.state.scene().pending()
            && a.state
                .scene()
                .shown()
                .actors
                .first()
                .is_some_and(|x| x.label.ends_with("on the character") && x.skin.is_some())
    });
    h.state_mut().state.apply(Command::SetWaypoints(vec![
        glam::DVec3::ZERO,
        glam::DVec3::new(0.0, 0.0, 300.0),
    ]));
    h.get_by_label("Synthesize scene").click();
    step_until(&mut h, "the walk on the character", |a| {
        a.state.walk().running().is_none()
            && !a.state.scene().pending()
            && a.state.scene().shown().actors.first().is_some_and(|x| {
                x.label.starts_with("walk") && x.label.ends_with("on the character")
            })
    });
    let scene = h.state().state.scene().shown().clone();
    let actor = &scene.actors[0];
    let skin = actor
        .skin
        .as_ref()
        .expect("the character's mesh over the walk");
    assert_eq!(skin.mesh.positions.len(), vertices);
    let sk = scene.skeleton.as_ref().unwrap();
    let nj = sk.num_joints();
    // Every frame's mesh stays on its bones: the boxes were 2 × 2 cm around each bone.
    let mut options = DrawOptions::default();
    let mut batch = FrameBatch::default();
    let mut pose = Vec::new();
    let mut worst: f64 = 0.0;
    for k in 0..=20 {
        let fraction = k as f64 / 20.0;
        build(
            &scene,
            fraction,
            &options,
            50.0,
            glam::DVec3::ZERO,
            &mut batch,
        );
        assert_eq!(batch.skins.len(), 1);
        assert!(batch.capsules.is_empty(), "the mesh alone by default");
        actor.shown_pose_at(fraction, nj, sk.up.vector(), false, &mut pose);
        worst = worst.max(farthest_from_its_bone(sk, &pose, &batch.skins[0]));
    }
    // The walk is drawn at the demo's leg length (stage units: cm).
    eprintln!("skinned vertices at most {worst:.3} stage units from their bones");
    assert!(worst < 3.5, "the skinned mesh leaves its bones: {worst:.2}");
    options.body = BodyShown::Bones;
    build(&scene, 0.5, &options, 50.0, glam::DVec3::ZERO, &mut batch);
    assert!(batch.skins.is_empty() && !batch.capsules.is_empty());
    options.body = BodyShown::Both;
    build(&scene, 0.5, &options, 50.0, glam::DVec3::ZERO, &mut batch);
    assert!(!batch.skins.is_empty() && !batch.capsules.is_empty());
    // The walk exported as glTF is the character's own file with the motion added.
    let glb = dir.path().join("walk.glb");
    h.state_mut().state.apply(Command::ExportWalk(glb.clone()));
    step_until(&mut h, "the export", |a| {
        a.state.files().running().is_none()
    });
    let written = motion_atlas::gltf_asset::GltfAsset::read(&glb).unwrap();
    assert_eq!(written.mesh_vertices(), vertices);
    assert_eq!(
        written.json["animations"][0]["name"],
        motion_atlas::export::ANIMATION_NAME
    );
    common::assert_valid_gltf(&[&glb]);
}
