//! glTF characters (`retarget … --to CHARACTER.glb`): five rigs made in code as an
//! animator's tool would write them (nodes whose local +Y runs along the bone, as Blender's,
//! an armature node above the skeleton, a skinned box per bone), a real Bandai walk retargeted
//! onto each, and the written files measured: limb directions against the source, the root
//! path, foot slide, the `.glb` with the character's own mesh through the Khronos validator
//! and Blender's importer. Bad files get errors that name them, and nothing is written.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::DVec3;
use motion_atlas::gltf_asset::{GltfAsset, glb_container};
use motion_atlas::motion::{Pose, Take};
use serde_json::{Value, json};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_motion-atlas")
}

use common::characters::{characters, write_rig};
use common::{ground_path, joint_named as index, read_take as read};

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
fn a_bandai_walk_retargets_onto_every_test_character() {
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
        // A partial map is a warning naming what is missing; a whole one says nothing.
        let missing: Vec<&str> = [(!build.hands, "left wrist"), (!build.toes, "left toe")]
            .into_iter()
            .filter_map(|(m, name)| m.then_some(name))
            .collect();
        if missing.is_empty() {
            assert!(!stderr.contains("warning"), "{stem}: {stderr}");
        }
        for m in missing {
            assert!(
                stderr.contains("warning") && stderr.contains(m),
                "{stem}: the missing {m} is not named: {stderr}"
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

    // The built-in demo character (what `bench gui` draws) is a valid, loadable character.
    let demo_character = d.join("demo-character.glb");
    std::fs::write(
        &demo_character,
        motion_atlas::demo::demo_character_glb(2000),
    )
    .unwrap();
    let asset = GltfAsset::read(&demo_character).unwrap();
    assert!(asset.mesh_vertices() >= 2000);
    let rig = asset.skin_rig().unwrap();
    assert_eq!(
        rig.nodes.len(),
        motion_atlas::demo::demo_skeleton().num_joints()
    );
    let mesh = asset.skinned_mesh(&rig).unwrap().unwrap();
    assert_eq!(mesh.positions.len(), asset.mesh_vertices());
    assert!(
        mesh.weights
            .iter()
            .all(|w| (w.iter().sum::<f32>() - 1.0).abs() < 1e-5)
    );
    common::assert_valid_gltf(&[demo_character.as_path()]);

    // A percent-encoded buffer URI (`my%20rig.bin`) names the file `my rig.bin`.
    let spaced = d.join("my rig.gltf");
    write_rig(&build(), &spaced, true);
    let mut doc: Value = serde_json::from_slice(&std::fs::read(&spaced).unwrap()).unwrap();
    doc["buffers"][0]["uri"] = json!("my%20rig.bin");
    std::fs::write(&spaced, serde_json::to_vec(&doc).unwrap()).unwrap();
    assert_eq!(GltfAsset::read(&spaced).unwrap().mesh_vertices(), vertices);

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
    let flat = edit("zero-scale.glb", &|j| {
        let armature = j["nodes"].as_array().unwrap().len() - 2;
        j["nodes"][armature]["scale"] = json!([0.0, 0.0, 0.0]);
    });
    let e = refused(&flat, d);
    assert!(e.contains("positive"), "{e}");

    // Nodes moved away from the pose the skin was bound in: read, and said.
    let moved = edit("moved.glb", &|j| {
        let nodes = j["nodes"].as_array().unwrap();
        let fore = nodes.iter().position(|n| n["name"] == "forearm.L").unwrap();
        j["nodes"][fore]["translation"][1] = json!(0.33);
    });
    let out = d.join("moved-out.bvh");
    let r = run(&[
        "retarget".as_ref(),
        d.join("source.bvh").as_os_str(),
        "--to".as_ref(),
        moved.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{stderr}");
    assert!(
        stderr.contains("inverse bind matrices") && stderr.contains("forearm.L"),
        "{stderr}"
    );
}
