//! Shared helpers of the integration tests.
#![allow(dead_code)]

pub mod characters;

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

/// Validates glTF files with the Khronos glTF validator: `tests/node/validate_gltf.cjs` run by
/// A BVH file as a take (a static `joint_Root` above moving hips re-rooted, as the CLI reads
/// it).
pub fn read_take(path: &std::path::Path) -> motion_atlas::motion::Take {
    use motion_atlas::motion::Take;
    let take = Take::from_bvh(&motion_atlas::bvh::Bvh::from_path(path).unwrap()).unwrap();
    take.promote_moving_child_root().unwrap_or(take)
}

/// The ground (X–Z) length of joint `hips`'s path over frames of world positions (Y-up).
pub fn ground_path(p: &[Vec<glam::DVec3>], hips: usize) -> f64 {
    p.windows(2)
        .map(|w| {
            let d = w[1][hips] - w[0][hips];
            (d.x * d.x + d.z * d.z).sqrt()
        })
        .sum()
}

/// The index of the joint named `name` (a panic naming it where there is none).
pub fn joint_named(take: &motion_atlas::motion::Take, name: &str) -> usize {
    take.skeleton
        .joint_index(name)
        .unwrap_or_else(|| panic!("no joint {name}"))
}

/// `node` with the npm package from `$MOTION_ATLAS_GLTF_VALIDATOR` (a `node_modules` folder;
/// CI sets it, and then the check must run). Returns the report per file, or `None` outside CI
/// when the validator is not installed.
pub fn validate_gltf(files: &[&std::path::Path]) -> Option<serde_json::Value> {
    let modules = match std::env::var_os("MOTION_ATLAS_GLTF_VALIDATOR") {
        Some(m) => PathBuf::from(m),
        None if std::env::var("CI").is_ok_and(|v| v == "true") => {
            panic!(
                "CI=true but MOTION_ATLAS_GLTF_VALIDATOR is not set: the glTF validator must run in CI"
            )
        }
        None => {
            eprintln!(
                "note: set MOTION_ATLAS_GLTF_VALIDATOR to a node_modules folder with gltf-validator to validate glTF output"
            );
            return None;
        }
    };
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/node/validate_gltf.cjs");
    let out = std::process::Command::new("node")
        .arg(script)
        .arg(modules)
        .args(files)
        .output()
        .expect("run node");
    assert!(
        out.status.success(),
        "the glTF validator failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(serde_json::from_slice(&out.stdout).expect("validator JSON"))
}

/// Asserts that the validator finds no error (and prints its warnings).
pub fn assert_valid_gltf(files: &[&std::path::Path]) {
    let Some(report) = validate_gltf(files) else {
        return;
    };
    for f in files {
        let r = &report[f.to_str().unwrap()];
        eprintln!(
            "{}: {} errors, {} warnings, {} infos",
            f.display(),
            r["errors"],
            r["warnings"],
            r["infos"]
        );
        assert_eq!(
            r["errors"].as_u64(),
            Some(0),
            "{}: {}",
            f.display(),
            r["messages"]
        );
    }
}

/// A `.glb` read back with `gltf-json`: per animated frame, every joint node's world position
/// (metres), by the node hierarchy (translation, rotation, scale) and the first animation's
/// samplers (one key per frame).
pub struct GlbPoses {
    pub names: Vec<String>,
    pub frames: usize,
    root: gltf_json::Root,
    bin: Vec<u8>,
}

impl GlbPoses {
    pub fn read(path: &std::path::Path) -> GlbPoses {
        let bytes = std::fs::read(path).unwrap();
        assert_eq!(&bytes[..4], b"glTF");
        let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap()) as usize;
        assert_eq!(u32_at(8), bytes.len(), "GLB length");
        let json_len = u32_at(12);
        assert_eq!(&bytes[16..20], b"JSON");
        let root = gltf_json::Root::from_slice(&bytes[20..20 + json_len]).unwrap();
        let bin_at = 20 + json_len;
        let bin_len = u32_at(bin_at);
        assert_eq!(&bytes[bin_at + 4..bin_at + 8], b"BIN\0");
        let bin = bytes[bin_at + 8..bin_at + 8 + bin_len].to_vec();
        let skin = &root.skins[0];
        let names = skin
            .joints
            .iter()
            .map(|j| root.nodes[j.value()].name.clone().unwrap_or_default())
            .collect();
        let anim = &root.animations[0];
        let input = &root.accessors[anim.samplers[0].input.value()];
        GlbPoses {
            names,
            frames: input.count.0 as usize,
            root,
            bin,
        }
    }

    fn floats(&self, accessor: usize) -> Vec<f32> {
        let a = &self.root.accessors[accessor];
        let view = &self.root.buffer_views[a.buffer_view.unwrap().value()];
        let start = view.byte_offset.map_or(0, |o| o.0 as usize)
            + a.byte_offset.map_or(0, |o| o.0 as usize);
        let len = view.byte_length.0 as usize;
        self.bin[start..start + len]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    /// World positions (metres) of the skin's joints at frame `f`.
    pub fn positions(&self, f: usize) -> Vec<glam::DVec3> {
        use gltf_json::animation::Property;
        let n = self.root.nodes.len();
        let mut t: Vec<glam::DVec3> = self
            .root
            .nodes
            .iter()
            .map(|node| glam::Vec3::from_array(node.translation.unwrap_or([0.0; 3])).as_dvec3())
            .collect();
        let mut r: Vec<glam::DQuat> = self
            .root
            .nodes
            .iter()
            .map(|node| {
                let q = node.rotation.map_or([0.0, 0.0, 0.0, 1.0], |q| q.0);
                glam::Quat::from_array(q).as_dquat()
            })
            .collect();
        let scale: Vec<glam::DVec3> = self
            .root
            .nodes
            .iter()
            .map(|node| glam::Vec3::from_array(node.scale.unwrap_or([1.0; 3])).as_dvec3())
            .collect();
        let anim = &self.root.animations[0];
        for c in &anim.channels {
            let s = &anim.samplers[c.sampler.value()];
            let values = self.floats(s.output.value());
            let node = c.target.node.value();
            match c.target.path.as_ref().unwrap() {
                Property::Translation => {
                    t[node] = glam::Vec3::from_slice(&values[f * 3..f * 3 + 3]).as_dvec3()
                }
                Property::Rotation => {
                    r[node] = glam::Quat::from_slice(&values[f * 4..f * 4 + 4]).as_dquat()
                }
                _ => {}
            }
        }
        let mut parent = vec![None; n];
        for (i, node) in self.root.nodes.iter().enumerate() {
            for c in node.children.iter().flatten() {
                parent[c.value()] = Some(i);
            }
        }
        let world = |mut i: usize| {
            let mut p = glam::DVec3::ZERO;
            loop {
                p = r[i] * (scale[i] * p) + t[i];
                match parent[i] {
                    Some(q) => i = q,
                    None => return p,
                }
            }
        };
        self.root.skins[0]
            .joints
            .iter()
            .map(|j| world(j.value()))
            .collect()
    }
}

/// Bone heads of a `.glb` as Blender's glTF importer makes them: `tests/blender/gltf_bone_heads.py`
/// run by `$MOTION_ATLAS_BLENDER` (CI sets it, and then the check must run). Per take frame,
/// bone name → head position (metres, Blender's Z-up axes); `None` outside CI without Blender.
pub fn blender_bone_heads(
    glb: &std::path::Path,
    fps: u32,
    frames: &[usize],
) -> Option<serde_json::Value> {
    blender_import(glb, fps, frames).map(|(heads, _)| heads)
}

/// [`blender_bone_heads`], and the vertex count of every mesh object Blender made (by name).
pub fn blender_import(
    glb: &std::path::Path,
    fps: u32,
    frames: &[usize],
) -> Option<(serde_json::Value, serde_json::Value)> {
    let blender = match std::env::var_os("MOTION_ATLAS_BLENDER") {
        Some(b) => b,
        None if std::env::var("CI").is_ok_and(|v| v == "true") => {
            panic!(
                "CI=true but MOTION_ATLAS_BLENDER is not set: Blender's glTF importer must run in CI"
            )
        }
        None => {
            eprintln!(
                "note: set MOTION_ATLAS_BLENDER to a blender binary to read glTF output with Blender"
            );
            return None;
        }
    };
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/blender/gltf_bone_heads.py");
    let list: Vec<String> = frames.iter().map(|f| f.to_string()).collect();
    let out = std::process::Command::new(blender)
        .args(["--background", "--factory-startup", "--python"])
        .arg(script)
        .arg("--")
        .arg(glb)
        .arg(fps.to_string())
        .arg(list.join(","))
        .output()
        .expect("run blender");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = |prefix: &str| stdout.lines().find_map(|l| l.strip_prefix(prefix));
    match (line("HEADS"), line("MESHES")) {
        (Some(heads), Some(meshes)) if out.status.success() => Some((
            serde_json::from_str(heads).expect("heads JSON"),
            serde_json::from_str(meshes).expect("meshes JSON"),
        )),
        _ => panic!(
            "Blender did not import {}:\n{stdout}\n{}",
            glb.display(),
            String::from_utf8_lossy(&out.stderr)
        ),
    }
}
