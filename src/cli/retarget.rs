//! `motion-atlas retarget IN.bvh --to CHARACTER.bvh --out OUT.bvh|OUT.glb`: a take moved onto
//! the animator's character, with the joint map, the scale and the foot skate of both.

use std::path::{Path, PathBuf};

use super::CliResult;
use crate::analysis::{SkateParams, foot_skate, joint_tracks};
use crate::motion::retarget::{RetargetParams, parse_joint_map, retarget};
use crate::motion::{Side, Take, find_foot};

#[derive(clap::Args, Debug)]
pub struct RetargetArgs {
    /// The take to retarget (BVH).
    pub input: PathBuf,
    /// The character: a BVH file whose hierarchy and offsets define the rig, or a glTF
    /// character (`.glb`, `.gltf`: the skin's joints, its meshes kept for a `.glb` out).
    #[arg(long = "to")]
    pub to: PathBuf,
    /// The output, `.bvh` or `.glb` (binary glTF 2.0).
    #[arg(long)]
    pub out: PathBuf,
    /// A joint table (TOML, `[joints]` of source joint = "character joint") overriding the
    /// joints matched by name and structure.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Pin the source's foot contacts on the character.
    #[arg(long, default_value = "on", value_parser = ["on", "off"])]
    pub foot_lock: String,
    #[command(flatten)]
    pub character: super::export::CharacterArgs,
    #[command(flatten)]
    pub output: super::export::OutputArgs,
    /// Print the joint map, the scale and foot-skate figures as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Reads a joint table file.
pub(super) fn read_map(path: &Path) -> anyhow::Result<Vec<(String, String, usize)>> {
    let text =
        std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    parse_joint_map(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

/// Mean ankle slide per contact frame (cm) and share of fast contact frames, both feet.
pub(super) fn skate_of(take: &Take) -> serde_json::Value {
    let sk = &take.skeleton;
    let feet: Vec<usize> = [Side::Left, Side::Right]
        .into_iter()
        .filter_map(|s| find_foot(sk, s))
        .collect();
    let cm = sk.units.cm_per_unit().unwrap_or(1.0);
    let params = SkateParams::from_cm_per_unit(cm);
    let fps = 1.0 / take.frame_time;
    let mut total = crate::analysis::FootSkate::default();
    for track in joint_tracks(take, &feet) {
        total.add(foot_skate(&track, sk.up, fps, &params));
    }
    serde_json::json!({
        "contact_frames": total.contact_frames,
        "mean_slide_cm": total.mean_slide() * cm,
        "fast_share": total.fast_share(),
    })
}

pub fn run(args: &RetargetArgs) -> CliResult {
    let source = super::export::read_take(&args.input)?;
    let character = super::export::read_character(&args.to, &args.character)?;
    let map = match &args.map {
        Some(p) => read_map(p)?,
        None => Vec::new(),
    };
    let params = RetargetParams {
        foot_lock: args.foot_lock == "on",
        map,
        ..RetargetParams::default()
    };
    let done = retarget(&source, &character, &params).map_err(|e| match &args.map {
        Some(p)
            if matches!(
                e,
                crate::motion::retarget::RetargetError::UnknownJoint { .. }
            ) =>
        {
            anyhow::anyhow!("{}: {e}", p.display())
        }
        _ => anyhow::anyhow!("{} onto {}: {e}", args.input.display(), args.to.display()),
    })?;
    if !done.missing.is_empty() {
        let missing: Vec<String> = done.missing.iter().map(|l| l.describe()).collect();
        let at_rest = &done.unmapped_target;
        let shown: Vec<&str> = at_rest.iter().take(12).map(String::as_str).collect();
        let more = at_rest.len().saturating_sub(shown.len());
        eprintln!(
            "warning: {}: the character has no {}: the bones beyond follow their parents at rest \
             ({} bones keep their rest rotation: {}{})",
            args.to.display(),
            missing.join(", "),
            at_rest.len(),
            shown.join(", "),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        );
    }
    let written =
        super::export::write_output(&done.take, &args.out, &args.output, Some(&character))?;
    if args.json {
        let json = serde_json::json!({
            "map": done.pairs.iter().map(|(s, t)| serde_json::json!({"source": s, "target": t})).collect::<Vec<_>>(),
            "unmapped_source": done.unmapped_source,
            "unmapped_target": done.unmapped_target,
            "missing_landmarks": done.missing.iter().map(|l| l.describe()).collect::<Vec<_>>(),
            "notes": character.notes(),
            "scale": done.scale,
            "floor": done.floor,
            "max_pin_residual": done.max_residual,
            "frames": written.num_frames(),
            "fps": 1.0 / written.frame_time,
            "skate": {"source": skate_of(&source), "result": skate_of(&done.take)},
        });
        println!("{}", serde_json::to_string_pretty(&json)?);
    } else {
        println!(
            "{}: {} frames on {} ({} joints; {} landmarks matched, scale {:.3})",
            args.out.display(),
            written.num_frames(),
            args.to.display(),
            character.skeleton.num_joints(),
            done.pairs.len(),
            done.scale
        );
    }
    Ok(())
}
