//! glTF characters (`retarget … --to CHARACTER.glb`): four rigs made here in code as an
//! animator's tool would write them (nodes whose local +Y runs along the bone, as Blender's,
//! an armature node above the skeleton, a skinned box per bone), a real Bandai walk retargeted
//! onto each, and the written files measured: limb directions against the source, the root
//! path, foot slide, the `.glb` with the character's own mesh through the Khronos validator
//! and Blender's importer. Bad files get errors that name them, and nothing is written.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::{DMat4, DQuat, DVec3};
use motion_atlas::gltf_asset::{GltfAsset, glb_container, pad4};
use motion_atlas::motion::{Pose, Take};
use serde_json::{Value, json};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_motion-atlas")
}

/// A bone of a test rig: its name, parent (index) and head at rest (metres, Y-up, facing +Z,
/// the character's left at +X).
struct Bone {
    name: String,
    parent: Option<usize>,
    head: DVec3,
}

/// How a rig family names the body: hips, spine joints, neck, head, and per side (`{s}`:
/// the side as the family writes it) clavicle, upper arm, forearm, hand, thigh, shin, foot, toe.
struct Names {
    hips: &'static str,
    spine: &'static [&'static str],
    neck: Option<&'static str>,
    head: Option<&'static str>,
    sided: [&'static str; 8],
    sides: [&'static str; 2],
}

/// What a test rig has beside its body.
struct Build {
    names: Names,
    hands: bool,
    /// Finger bones under each hand, face bones under the head, helpers on the spine.
    extras: bool,
    /// Arms lowered by this many degrees from the T-pose.
    a_pose_deg: f64,
    /// The armature node's transform: uniform scale and rotation (the heads are written in
    /// its frame).
    armature_scale: f64,
    armature_rotation: DQuat,
}

fn bones(b: &Build) -> Vec<Bone> {
    let mut out: Vec<Bone> = Vec::new();
    let mut add = |name: String, parent: Option<usize>, head: DVec3| {
        out.push(Bone { name, parent, head });
        out.len() - 1
    };
    let n = &b.names;
    let hips = add(n.hips.into(), None, DVec3::new(0.0, 0.95, 0.0));
    let mut top = hips;
    let steps = n.spine.len() as f64;
    for (i, s) in n.spine.iter().enumerate() {
        let y = 1.02 + 0.43 * (i as f64) / steps;
        top = add(s.to_string(), Some(top), DVec3::new(0.0, y, 0.0));
    }
    let chest = top;
    let mut head_parent = chest;
    if let Some(neck) = n.neck {
        head_parent = add(neck.into(), Some(chest), DVec3::new(0.0, 1.50, 0.0));
    }
    if let Some(head) = n.head {
        let h = add(head.into(), Some(head_parent), DVec3::new(0.0, 1.60, 0.0));
        if b.extras {
            let face = add("face".into(), Some(h), DVec3::new(0.0, 1.65, 0.06));
            add("eye.L".into(), Some(face), DVec3::new(0.03, 1.68, 0.09));
            add("eye.R".into(), Some(face), DVec3::new(-0.03, 1.68, 0.09));
            add("jaw".into(), Some(face), DVec3::new(0.0, 1.60, 0.05));
        }
    }
    if b.extras {
        add("pelvis.L".into(), Some(hips), DVec3::new(0.06, 0.97, 0.02));
        add("breast.L".into(), Some(chest), DVec3::new(0.08, 1.32, 0.08));
    }
    for (side, x) in [(0, 1.0), (1, -1.0)] {
        let name = |part: usize| n.sided[part].replace("{s}", n.sides[side]);
        // The arm, lowered about the shoulder joint for an A-pose.
        let shoulder = DVec3::new(0.17 * x, 1.45, 0.0);
        let lower = DQuat::from_rotation_z(-x * b.a_pose_deg.to_radians());
        let arm = |reach: f64| shoulder + lower * DVec3::new(reach * x, 0.0, 0.0);
        let clavicle = add(name(0), Some(chest), DVec3::new(0.03 * x, 1.45, 0.0));
        let upper = add(name(1), Some(clavicle), arm(0.0));
        let fore = add(name(2), Some(upper), arm(0.28));
        if b.hands {
            let hand = add(name(3), Some(fore), arm(0.53));
            if b.extras {
                for (f, z) in [("f_index", 0.03), ("f_middle", 0.0), ("f_ring", -0.03)] {
                    let mut p = hand;
                    for k in 1..=3 {
                        let at = arm(0.60 + 0.025 * k as f64) + DVec3::Z * z;
                        p = add(format!("{f}.0{k}.{}", n.sides[side]), Some(p), at);
                    }
                }
                let at = arm(0.56) + DVec3::Z * 0.05;
                add(format!("thumb.01.{}", n.sides[side]), Some(hand), at);
            }
        }
        let thigh = add(name(4), Some(hips), DVec3::new(0.09 * x, 0.92, 0.0));
        let shin = add(name(5), Some(thigh), DVec3::new(0.09 * x, 0.50, 0.01));
        let foot = add(name(6), Some(shin), DVec3::new(0.09 * x, 0.08, -0.02));
        // The foot as long for the leg as a person's (the Bandai captures': 0.15 of the leg),
        // so that the toes' accelerations compare with the source's by the size ratio alone.
        add(name(7), Some(foot), DVec3::new(0.09 * x, 0.03, 0.10));
        if b.extras {
            add(
                format!("heel.02.{}", n.sides[side]),
                Some(foot),
                DVec3::new(0.09 * x, 0.0, -0.05),
            );
        }
    }
    out
}

/// A GLB of `bones` with a skin, a box per bone skinned to it, and the armature node above
/// (`external`: a `.gltf` with its buffer in `NAME.bin` instead).
fn write_rig(b: &Build, path: &Path, external: bool) -> usize {
    let bones = bones(b);
    let nb = bones.len();
    // World frames: each bone's +Y along its first child (a leaf continues its parent).
    let mut rot = vec![DQuat::IDENTITY; nb];
    for i in 0..nb {
        let child = (0..nb).find(|&c| bones[c].parent == Some(i));
        let dir = match (child, bones[i].parent) {
            (Some(c), _) => bones[c].head - bones[i].head,
            (None, Some(p)) => bones[i].head - bones[p].head,
            (None, None) => DVec3::Y,
        };
        rot[i] = DQuat::from_rotation_arc(DVec3::Y, dir.normalize());
    }
    let s = b.armature_scale;
    let world =
        |i: usize| DMat4::from_scale_rotation_translation(DVec3::splat(s), rot[i], bones[i].head);
    let armature =
        DMat4::from_scale_rotation_translation(DVec3::splat(s), b.armature_rotation, DVec3::ZERO);
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut add = |bytes: Vec<u8>, accessor: Value| {
        pad4(&mut bin);
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
        bin.extend(bytes);
        let mut a = accessor;
        a["bufferView"] = json!(views.len() - 1);
        accessors.push(a);
        accessors.len() - 1
    };
    let floats = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let mut nodes: Vec<Value> = Vec::new();
    for i in 0..nb {
        let parent = bones[i].parent.map_or(armature, world);
        let local = parent.inverse() * world(i);
        let (scale, r, t) = local.to_scale_rotation_translation();
        let mut node = json!({
            "name": bones[i].name,
            "translation": t.as_vec3().to_array(),
            "rotation": r.normalize().as_quat().to_array(),
        });
        if (scale - DVec3::ONE).length() > 1e-9 {
            node["scale"] = json!(scale.as_vec3().to_array());
        }
        let children: Vec<usize> = (0..nb).filter(|&c| bones[c].parent == Some(i)).collect();
        if !children.is_empty() {
            node["children"] = json!(children);
        }
        nodes.push(node);
    }
    let ibm: Vec<f32> = (0..nb)
        .flat_map(|i| world(i).inverse().as_mat4().to_cols_array())
        .collect();
    let ibm = add(
        floats(&ibm),
        json!({"componentType": 5126, "count": nb, "type": "MAT4"}),
    );
    // A box around each bone, all its weight on the bone.
    let (mut pos, mut joints, mut weights, mut index) = (vec![], vec![], vec![], vec![]);
    for i in 0..nb {
        let Some(p) = bones[i].parent else { continue };
        let (a, c) = (bones[p].head, bones[i].head);
        let axis = (c - a).normalize_or(DVec3::Y);
        let u = axis.any_orthonormal_vector() * 0.02;
        let v = axis.cross(u);
        let base = (pos.len() / 3) as u16;
        for end in [a, c] {
            for (du, dv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                pos.extend((end + u * du + v * dv).as_vec3().to_array());
                joints.extend([p as u16, 0, 0, 0]);
                weights.extend([1.0f32, 0.0, 0.0, 0.0]);
            }
        }
        for [x, y, z] in [
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
        ] {
            index.extend([base + x, base + y, base + z]);
        }
    }
    let vertices = pos.len() / 3;
    let (lo, hi) = pos
        .chunks(3)
        .fold(([f32::MAX; 3], [f32::MIN; 3]), |(l, h), p| {
            (
                [l[0].min(p[0]), l[1].min(p[1]), l[2].min(p[2])],
                [h[0].max(p[0]), h[1].max(p[1]), h[2].max(p[2])],
            )
        });
    let position = add(
        floats(&pos),
        json!({"componentType": 5126, "count": vertices, "type": "VEC3", "min": lo, "max": hi}),
    );
    let joints_acc = add(
        joints.iter().flat_map(|x| x.to_le_bytes()).collect(),
        json!({"componentType": 5123, "count": vertices, "type": "VEC4"}),
    );
    let weights_acc = add(
        floats(&weights),
        json!({"componentType": 5126, "count": vertices, "type": "VEC4"}),
    );
    let indices = add(
        index.iter().flat_map(|x| x.to_le_bytes()).collect(),
        json!({"componentType": 5123, "count": index.len(), "type": "SCALAR"}),
    );
    pad4(&mut bin);
    let (arm_scale, arm_rot, _) = armature.to_scale_rotation_translation();
    let armature_node = nb;
    let mesh_node = nb + 1;
    nodes.push(json!({
        "name": "Armature",
        "children": [0],
        "rotation": arm_rot.as_quat().to_array(),
        "scale": arm_scale.as_vec3().to_array(),
    }));
    nodes.push(json!({"name": "Body", "mesh": 0, "skin": 0}));
    let buffer = if external {
        let name = format!("{}.bin", path.file_stem().unwrap().to_str().unwrap());
        std::fs::write(path.with_file_name(&name), &bin).unwrap();
        json!({"byteLength": bin.len(), "uri": name})
    } else {
        json!({"byteLength": bin.len()})
    };
    let doc = json!({
        "asset": {"version": "2.0", "generator": "motion-atlas tests"},
        "scene": 0,
        "scenes": [{"nodes": [armature_node, mesh_node]}],
        "nodes": nodes,
        "skins": [{"name": "Armature", "joints": (0..nb).collect::<Vec<_>>(), "inverseBindMatrices": ibm, "skeleton": 0}],
        "meshes": [{"name": "Body", "primitives": [{
            "attributes": {"POSITION": position, "JOINTS_0": joints_acc, "WEIGHTS_0": weights_acc},
            "indices": indices, "material": 0}]}],
        "materials": [{"name": "skin", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.6, 0.5, 1.0]}}],
        "buffers": [buffer],
        "bufferViews": views,
        "accessors": accessors,
    });
    let text = serde_json::to_vec(&doc).unwrap();
    if external {
        std::fs::write(path, text).unwrap();
    } else {
        std::fs::write(path, glb_container(&text, &bin)).unwrap();
    }
    vertices
}

const RIGIFY: Names = Names {
    hips: "spine",
    spine: &["spine.001", "spine.002", "spine.003"],
    neck: Some("spine.004"),
    head: Some("spine.006"),
    sided: [
        "shoulder.{s}",
        "upper_arm.{s}",
        "forearm.{s}",
        "hand.{s}",
        "thigh.{s}",
        "shin.{s}",
        "foot.{s}",
        "toe.{s}",
    ],
    sides: ["L", "R"],
};

const VRM: Names = Names {
    hips: "J_Bip_C_Hips",
    spine: &["J_Bip_C_Spine", "J_Bip_C_Chest", "J_Bip_C_UpperChest"],
    neck: Some("J_Bip_C_Neck"),
    head: Some("J_Bip_C_Head"),
    sided: [
        "J_Bip_{s}_Shoulder",
        "J_Bip_{s}_UpperArm",
        "J_Bip_{s}_LowerArm",
        "J_Bip_{s}_Hand",
        "J_Bip_{s}_UpperLeg",
        "J_Bip_{s}_LowerLeg",
        "J_Bip_{s}_Foot",
        "J_Bip_{s}_ToeBase",
    ],
    sides: ["L", "R"],
};

const UNITY: Names = Names {
    hips: "Hips",
    spine: &["Spine", "Chest"],
    neck: None,
    head: Some("Head"),
    sided: [
        "{s}Shoulder",
        "{s}UpperArm",
        "{s}LowerArm",
        "{s}Hand",
        "{s}UpperLeg",
        "{s}LowerLeg",
        "{s}Foot",
        "{s}Toes",
    ],
    sides: ["Left", "Right"],
};

/// The test characters: (file stem, how it is built).
fn characters() -> Vec<(&'static str, Build)> {
    vec![
        (
            "rigify",
            Build {
                names: RIGIFY,
                hands: true,
                extras: true,
                a_pose_deg: 0.0,
                armature_scale: 1.0,
                armature_rotation: DQuat::IDENTITY,
            },
        ),
        (
            "no-hands",
            Build {
                names: RIGIFY,
                hands: false,
                extras: false,
                a_pose_deg: 0.0,
                armature_scale: 1.0,
                armature_rotation: DQuat::IDENTITY,
            },
        ),
        (
            "vrm",
            Build {
                names: VRM,
                hands: true,
                extras: false,
                a_pose_deg: 0.0,
                armature_scale: 1.0,
                armature_rotation: DQuat::IDENTITY,
            },
        ),
        (
            "unity-a-pose",
            Build {
                names: UNITY,
                hands: true,
                extras: false,
                a_pose_deg: 45.0,
                // Authored in centimetres, Z-up: the armature scales and turns it.
                armature_scale: 0.01,
                armature_rotation: DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2),
            },
        ),
    ]
}

use common::{joint_named as index, read_take as read};

/// Joint positions with End Sites after the joints, per frame.
fn points(take: &Take) -> Vec<Vec<DVec3>> {
    let mut pose = Pose::new(&take.skeleton);
    (0..take.num_frames())
        .map(|f| {
            pose.compute(take, f);
            let mut p = pose.positions.clone();
            p.extend(pose.end_site_positions(&take.skeleton));
            p
        })
        .collect()
}

/// A joint by name, or an End Site by the name `JOINT tip` (its index in [`points`]).
fn point_index(take: &Take, name: &str) -> usize {
    if let Some(j) = take.skeleton.joint_index(name) {
        return j;
    }
    let e = take
        .skeleton
        .end_sites
        .iter()
        .position(|e| take.skeleton.joints[e.parent].name == name.trim_end_matches(" tip"))
        .unwrap_or_else(|| panic!("no joint or tip {name}"));
    take.skeleton.num_joints() + e
}

fn ground_path(p: &[Vec<DVec3>], hips: usize) -> f64 {
    p.windows(2)
        .map(|w| {
            let d = w[1][hips] - w[0][hips];
            (d.x * d.x + d.z * d.z).sqrt()
        })
        .sum()
}

/// Mean slide per contact frame of both ankles (cm) and the share of fast contact frames.
fn skate(take: &Take, ankles: [&str; 2]) -> (f64, f64) {
    use motion_atlas::analysis::{FootSkate, SkateParams, foot_skate};
    let cm = take.skeleton.units.cm_per_unit().unwrap();
    let p = points(take);
    let mut total = FootSkate::default();
    for a in ankles {
        let a = index(take, a);
        let track: Vec<DVec3> = p.iter().map(|f| f[a]).collect();
        total.add(foot_skate(
            &track,
            take.skeleton.up,
            1.0 / take.frame_time,
            &SkateParams::from_cm_per_unit(cm),
        ));
    }
    (total.mean_slide() * cm, total.fast_share())
}

fn run(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(bin()).args(args).output().unwrap()
}

#[test]
fn a_bandai_walk_retargets_onto_four_gltf_characters() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let source_path =
        shared.join("mocap/bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh");
    let dir = tempfile::tempdir().unwrap();
    let source = read(&source_path);
    let ps = points(&source);
    let s_cm = source.skeleton.units.cm_per_unit().unwrap();
    let limb = |side: &str, a: &str, b: &str| (format!("{a}_{side}"), format!("{b}_{side}"));
    let mut glbs: Vec<PathBuf> = Vec::new();
    for (stem, build) in characters() {
        let character = dir.path().join(format!("{stem}.glb"));
        let vertices = write_rig(&build, &character, false);
        let (bvh_out, glb_out) = (
            dir.path().join(format!("{stem}-out.bvh")),
            dir.path().join(format!("{stem}-out.glb")),
        );
        let mut stderr = String::new();
        for out in [&bvh_out, &glb_out] {
            let r = run(&[
                "retarget".as_ref(),
                source_path.as_os_str(),
                "--to".as_ref(),
                character.as_os_str(),
                "--out".as_ref(),
                out.as_os_str(),
                "--json".as_ref(),
            ]);
            stderr = String::from_utf8_lossy(&r.stderr).into_owned();
            assert!(r.status.success(), "{stem}: {stderr}");
        }
        let res = read(&bvh_out);
        assert_eq!(res.num_frames(), source.num_frames(), "{stem}");
        let pt = points(&res);
        let n = &build.names;
        let name = |part: usize, side: usize| n.sided[part].replace("{s}", n.sides[side]);
        // Limb directions: (source from, source to, character from, character to).
        let mut worst: f64 = 0.0;
        for (side, s) in [(0, "L"), (1, "R")] {
            let wrist = if build.hands {
                name(3, side)
            } else {
                format!("{} tip", name(2, side))
            };
            let pairs = [
                (
                    limb(s, "UpperLeg", "LowerLeg"),
                    (name(4, side), name(5, side)),
                ),
                (limb(s, "LowerLeg", "Foot"), (name(5, side), name(6, side))),
                (
                    limb(s, "UpperArm", "LowerArm"),
                    (name(1, side), name(2, side)),
                ),
                (limb(s, "LowerArm", "Hand"), (name(2, side), wrist)),
            ];
            for ((sa, sb), (ta, tb)) in pairs {
                let (sa, sb) = (point_index(&source, &sa), point_index(&source, &sb));
                let (ta, tb) = (point_index(&res, &ta), point_index(&res, &tb));
                let mean = ps
                    .iter()
                    .zip(&pt)
                    .map(|(s, t)| (s[sb] - s[sa]).angle_between(t[tb] - t[ta]).to_degrees())
                    .sum::<f64>()
                    / ps.len() as f64;
                worst = worst.max(mean);
            }
        }
        // The root path: the source's scaled by the leg ratio.
        let leg = |t: &Take, a: &str, b: &str, c: &str| {
            let p = &points(t)[0];
            (p[index(t, a)].distance(p[index(t, b)]) + p[index(t, b)].distance(p[index(t, c)]))
                * t.skeleton.units.cm_per_unit().unwrap()
        };
        let k = leg(&res, &name(4, 0), &name(5, 0), &name(6, 0))
            / leg(&source, "UpperLeg_L", "LowerLeg_L", "Foot_L");
        let ls = ground_path(&ps, index(&source, "Hips")) * s_cm;
        let lt = ground_path(&pt, index(&res, n.hips)) * 100.0;
        let path_error = (lt - k * ls).abs() / (k * ls);
        let (slide_s, fast_s) = skate(&source, ["Foot_L", "Foot_R"]);
        let (slide_t, fast_t) = skate(&res, [&name(6, 0), &name(6, 1)]);
        eprintln!(
            "{stem}: worst limb {worst:.2}°, ground path {:.3} % off, slide {slide_s:.3} → \
             {slide_t:.3} cm, fast {fast_s:.3} → {fast_t:.3}",
            100.0 * path_error
        );
        assert!(worst <= 5.0, "{stem}: limb directions {worst:.2}°");
        assert!(path_error <= 0.02, "{stem}: ground path");
        assert!(slide_t <= 1.2 * slide_s, "{stem}: foot slide");
        assert!(
            fast_t <= 2.0 * fast_s.max(0.01),
            "{stem}: fast contact frames"
        );
        // How it moves: the largest joint acceleration per frame against the source's, in
        // centimetres, over the size ratio (a character k times as large moves k times as far).
        let quality = |t: &Take, name: &str| {
            use motion_atlas::analysis::{QualityParams, TakeMotion};
            TakeMotion::measure(t)
                .quality(name, &QualityParams::default(), None)
                .unwrap()
        };
        let (qs, qt) = (quality(&source, "source"), quality(&res, stem));
        let cm_ratio = |a: f64, b: f64| (a * 100.0) / (b * s_cm) / k;
        let p99 = cm_ratio(qt.acceleration.p99, qs.acceleration.p99);
        let max = cm_ratio(qt.acceleration.max, qs.acceleration.max);
        eprintln!(
            "{stem}: acceleration p99 {p99:.3}×, max {max:.3}× the source's (scaled by {k:.3}; largest {} at {}, source {} at {})",
            qt.acceleration.max_joint,
            qt.acceleration.max_frame,
            qs.acceleration.max_joint,
            qs.acceleration.max_frame
        );
        assert!(p99 <= 1.25 && max <= 1.25, "{stem}: acceleration");
        if build.hands {
            assert!(!stderr.contains("warning"), "{stem}: {stderr}");
        } else {
            assert!(
                stderr.contains("warning") && stderr.contains("left wrist"),
                "{stem}: the missing hands are not named: {stderr}"
            );
        }
        // The .glb: the character's mesh as it was, our animation added.
        let written = GltfAsset::read(&glb_out).unwrap();
        assert_eq!(written.mesh_vertices(), vertices, "{stem}: mesh vertices");
        assert_eq!(written.document().skins().count(), 1, "{stem}");
        let poses = common::GlbPoses::read(&glb_out);
        assert_eq!(poses.frames, source.num_frames());
        // The glTF's joints where the BVH export puts them (metres), first, middle, last frame.
        let nf = res.num_frames();
        for f in [0, nf / 2, nf - 1] {
            let g = poses.positions(f);
            let b = &pt[f];
            for (j, gname) in poses.names.iter().enumerate() {
                let d = g[j].distance(b[index(&res, gname)]) * 100.0;
                assert!(
                    d < 0.1,
                    "{stem}: frame {f}: {gname} {d:.3} cm from the BVH export"
                );
            }
        }
        // Blender's importer: the mesh, and every bone head where the BVH export puts it.
        let fps = (1.0 / res.frame_time).round() as u32;
        let frames = [0, nf / 2, nf - 1];
        if let Some((heads, meshes)) = common::blender_import(&glb_out, fps, &frames) {
            let total: u64 = meshes
                .as_object()
                .unwrap()
                .values()
                .filter_map(Value::as_u64)
                .sum();
            assert_eq!(
                total as usize, vertices,
                "{stem}: Blender's meshes {meshes}"
            );
            let mut worst: f64 = 0.0;
            for f in frames {
                for (bone, h) in heads[f.to_string()].as_object().unwrap() {
                    let h: Vec<f64> = h
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|v| v.as_f64().unwrap())
                        .collect();
                    // Blender's Z-up (x, y, z) is glTF's (x, -z, y).
                    let p = DVec3::new(h[0], h[2], -h[1]);
                    let d = p.distance(pt[f][index(&res, bone)]) * 100.0;
                    worst = worst.max(d);
                }
            }
            eprintln!("{stem}: Blender's bone heads within {worst:.4} cm of the BVH export");
            assert!(
                worst < 0.1,
                "{stem}: Blender's bone heads {worst:.3} cm off"
            );
        }
        glbs.push(glb_out);
    }
    let files: Vec<&Path> = glbs.iter().map(PathBuf::as_path).collect();
    common::assert_valid_gltf(&files);
}

/// `retarget` onto `character`, expected to fail: its stderr, after checking that no output
/// was written.
fn refused(character: &Path, dir: &Path) -> String {
    let source = dir.join("source.bvh");
    let out = dir.join("refused.glb");
    let r = run(&[
        "retarget".as_ref(),
        source.as_os_str(),
        "--to".as_ref(),
        character.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    let stderr = String::from_utf8_lossy(&r.stderr).into_owned();
    assert!(!r.status.success(), "{}: accepted", character.display());
    assert!(!out.exists(), "{}: a file was written", character.display());
    assert!(
        stderr.contains(&character.display().to_string()),
        "the error does not name the file: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    eprintln!("{stderr}");
    stderr
}

#[test]
fn gltf_characters_with_external_buffers_load_and_bad_ones_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A short source take of our own: the demo's first walk.
    let demo = run(&[
        "demo".as_ref(),
        "--out".as_ref(),
        d.join("demo").as_os_str(),
    ]);
    assert!(
        demo.status.success(),
        "{}",
        String::from_utf8_lossy(&demo.stderr)
    );
    let first = std::fs::read_dir(d.join("demo"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
        .min()
        .expect("a demo take");
    std::fs::copy(&first, d.join("source.bvh")).unwrap();
    let build = || characters().remove(0).1;

    // A .gltf with its buffer beside it loads; the .glb out carries the buffer inside.
    let gltf = d.join("external.gltf");
    let vertices = write_rig(&build(), &gltf, true);
    let out = d.join("external-out.glb");
    let r = run(&[
        "retarget".as_ref(),
        d.join("source.bvh").as_os_str(),
        "--to".as_ref(),
        gltf.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let written = GltfAsset::read(&out).unwrap();
    assert_eq!(written.mesh_vertices(), vertices);
    assert!(written.json["buffers"][0].get("uri").is_none());
    common::assert_valid_gltf(&[out.as_path()]);

    // Its buffer missing.
    std::fs::remove_file(d.join("external.bin")).unwrap();
    let e = refused(&gltf, d);
    assert!(e.contains("external.bin"), "{e}");

    // A truncated .glb.
    let whole = d.join("whole.glb");
    write_rig(&build(), &whole, false);
    let bytes = std::fs::read(&whole).unwrap();
    let cut = d.join("truncated.glb");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let e = refused(&cut, d);
    assert!(e.contains("truncated"), "{e}");

    // A .glb without a skin, and one whose joints are two trees.
    let edit = |name: &str, change: &dyn Fn(&mut Value)| {
        let asset = GltfAsset::read(&whole).unwrap();
        let mut json = asset.json.clone();
        change(&mut json);
        let path = d.join(name);
        std::fs::write(
            &path,
            glb_container(&serde_json::to_vec(&json).unwrap(), &asset.bin),
        )
        .unwrap();
        path
    };
    let no_skin = edit("no-skin.glb", &|j| {
        j.as_object_mut().unwrap().remove("skins");
        let body = j["nodes"].as_array().unwrap().len() - 1;
        j["nodes"][body].as_object_mut().unwrap().remove("skin");
    });
    let e = refused(&no_skin, d);
    assert!(e.contains("no skin"), "{e}");
    let two_trees = edit("two-trees.glb", &|j| {
        // The left thigh's subtree moved from the hips up to the armature.
        let nodes = j["nodes"].as_array().unwrap();
        let thigh = nodes.iter().position(|n| n["name"] == "thigh.L").unwrap();
        let hips_children: Vec<Value> = nodes[0]["children"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|c| c.as_u64() != Some(thigh as u64))
            .cloned()
            .collect();
        let armature = nodes.iter().position(|n| n["name"] == "Armature").unwrap();
        j["nodes"][0]["children"] = json!(hips_children);
        j["nodes"][armature]["children"] = json!([0, thigh]);
    });
    let e = refused(&two_trees, d);
    assert!(e.contains("not one tree"), "{e}");
}
