//! `synthesize`: a scene (walks along ground paths, reaches, stands) or one walk along a path,
//! from the models of a folder, as one continuous BVH.

use std::path::{Path, PathBuf};

use glam::DVec3;

use super::CliResult;
use super::model::parse_on_off;
use crate::motion::UpAxis;
use crate::stats::{
    MODEL_EXTENSION, MotionModel, Scene, SceneModels, SceneParams, Shot, WalkModels, WalkParams,
    ground_point, load_model, synthesize_scene,
};

#[derive(clap::Args, Debug)]
pub struct SynthesizeArgs {
    /// A folder of model files written by `build` (its stance-step primitives, reaches and
    /// `stand`).
    pub models: PathBuf,
    /// Ground waypoints in the models' file units, e.g. "0,0 0,500 500,500" (X,Z for Y-up data;
    /// the ground axes of the up axis otherwise). The walk starts at the first, facing the
    /// second. The one-walk scene.
    #[arg(
        long,
        allow_hyphen_values = true,
        required_unless_present = "scene",
        conflicts_with = "scene"
    )]
    pub path: Option<String>,
    /// A scene file: `[[action]]` tables of `walk = [[x, z], …]`, `reach = "PRIMITIVE"` (with
    /// `joint`, `target = [x, y, z]`, `at = "apex"` or seconds) and `stand = SECONDS`.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// The file to write: `.bvh`, or `.glb` (binary glTF 2.0).
    #[arg(long)]
    pub out: PathBuf,
    /// Primitives to alternate (default: the folder's left / right stance cycle steps).
    #[arg(long, value_delimiter = ',')]
    pub sequence: Vec<String>,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Pin the stance feet with two-bone IK.
    #[arg(long, default_value = "on", value_parser = parse_on_off, action = clap::ArgAction::Set)]
    pub foot_lock: bool,
    /// Print steps, errors, frames and time as JSON.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub character: super::export::CharacterOption,
    #[command(flatten)]
    pub output: super::export::OutputArgs,
}

/// Parses `"X,Z X,Z …"` into ground points of `up`.
pub fn parse_path(text: &str, up: UpAxis) -> anyhow::Result<Vec<DVec3>> {
    let axes = up.ground_indices().map(|i| ["X", "Y", "Z"][i]).join(",");
    let points = text
        .split_whitespace()
        .enumerate()
        .map(|(i, pair)| {
            let v: Vec<f64> = pair
                .split(',')
                .map(|s| s.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| {
                    anyhow::anyhow!(
                        "--path: waypoint {} `{pair}`: expected {axes} (two numbers)",
                        i + 1
                    )
                })?;
            match v[..] {
                [a, b] if a.is_finite() && b.is_finite() => Ok(ground_point(up, a, b)),
                _ => Err(anyhow::anyhow!(
                    "--path: waypoint {} `{pair}`: expected {axes} (two finite numbers)",
                    i + 1
                )),
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    if points.len() < 2 {
        return Err(anyhow::anyhow!(
            "--path: at least 2 waypoints are needed (`{axes} {axes} …`), got {}",
            points.len()
        ));
    }
    Ok(points)
}

/// Every model file in `dir`, sorted by file name.
pub fn load_models(dir: &Path) -> anyhow::Result<Vec<(PathBuf, MotionModel)>> {
    let entries = std::fs::read_dir(dir).map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == MODEL_EXTENSION))
        .collect();
    paths.sort();
    if paths.is_empty() {
        return Err(anyhow::anyhow!(
            "{}: no .{MODEL_EXTENSION} files",
            dir.display()
        ));
    }
    paths
        .into_iter()
        .map(|p| {
            load_model(&p)
                .map(|m| (p.clone(), m))
                .map_err(anyhow::Error::from)
        })
        .collect()
}

/// The step models of a walk: `sequence` by name, or the folder's stance steps.
pub fn walk_models<'a>(
    models: &'a [(PathBuf, MotionModel)],
    sequence: &[String],
    dir: &Path,
) -> anyhow::Result<WalkModels<'a>> {
    let names: Vec<&str> = models.iter().map(|(_, m)| m.name.as_str()).collect();
    if sequence.is_empty() {
        let all: Vec<&MotionModel> = models.iter().map(|(_, m)| m).collect();
        let walk = WalkModels::from_models(&all);
        if walk.cycle.is_empty() {
            return Err(anyhow::anyhow!(
                "{}: no models of stance cycle steps (models: {}); build them from `steps` \
                 primitives or name them with --sequence",
                dir.display(),
                names.join(", ")
            ));
        }
        return Ok(walk);
    }
    let cycle = sequence
        .iter()
        .map(|name| {
            models
                .iter()
                .map(|(_, m)| m)
                .find(|m| &m.name == name)
                .ok_or_else(|| {
                    anyhow::anyhow!(
                        "{}: no model of primitive `{name}` (models: {})",
                        dir.display(),
                        names.join(", ")
                    )
                })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(WalkModels {
        cycle,
        ..WalkModels::default()
    })
}

/// The `--json` report.
pub fn shot_json(shot: &Shot) -> serde_json::Value {
    serde_json::json!({
        "actions": shot.actions,
        "steps": shot.steps,
        "waypoint_errors": shot.waypoint_errors,
        "warnings": shot.warnings,
        "frames": shot.take.num_frames(),
        "seconds": shot.seconds,
    })
}

pub fn run(args: &SynthesizeArgs) -> CliResult {
    args.output.check()?;
    let character = args.character.load()?;
    let models = load_models(&args.models)?;
    let all: Vec<&MotionModel> = models.iter().map(|(_, m)| m).collect();
    let skeleton = &all[0].skeleton;
    let (scene, scene_models) = match (&args.path, &args.scene) {
        (Some(path), _) => {
            let walk = walk_models(&models, &args.sequence, &args.models)?;
            let scene = Scene::walk(parse_path(path, skeleton.up)?);
            let all = walk
                .cycle
                .iter()
                .chain(&walk.start)
                .chain(&walk.end)
                .copied()
                .collect();
            (scene, SceneModels { walk, all })
        }
        (None, Some(file)) => {
            let scene = Scene::from_path(file, skeleton.up)?;
            let mut scene_models = SceneModels::from_models(&all);
            if !args.sequence.is_empty() {
                scene_models.walk = walk_models(&models, &args.sequence, &args.models)?;
            }
            (scene, scene_models)
        }
        (None, None) => return Err(anyhow::Error::msg("give --path or --scene")),
    };
    let params = SceneParams {
        walk: WalkParams {
            seed: args.seed,
            foot_lock: args.foot_lock,
            ..WalkParams::default()
        },
        ..SceneParams::default()
    };
    let shot = synthesize_scene(scene_models, &scene, &params, &crate::progress::NoProgress)
        .map_err(|e| match &args.scene {
            Some(file) => anyhow::anyhow!("{}: {e}", file.display()),
            None => anyhow::Error::from(e),
        })?;
    for w in &shot.warnings {
        eprintln!("warning: {w}");
    }
    let take = super::export::on_character(shot.take.clone(), character.as_ref())?;
    let written = super::export::write_output(&take, &args.out, &args.output, character.as_ref())?;
    if args.json {
        let mut json = shot_json(&shot);
        json["written_frames"] = written.num_frames().into();
        json["fps"] = (1.0 / written.frame_time).into();
        println!("{}", serde_json::to_string_pretty(&json)?);
    } else {
        println!(
            "wrote {}: {} actions, {} steps, {} frames ({:.1} s of motion) in {:.3} s; largest waypoint error {:.2} file units",
            args.out.display(),
            shot.actions.len(),
            shot.steps.len(),
            written.num_frames(),
            written.num_frames() as f64 * written.frame_time,
            shot.seconds,
            shot.waypoint_errors.iter().fold(0.0f64, |a, b| a.max(*b))
        );
    }
    Ok(())
}
