//! `synthesize`: a walk along a ground path from the stance-step models of a folder, as one
//! continuous BVH.

use std::path::{Path, PathBuf};

use glam::DVec3;

use super::CliResult;
use super::model::parse_on_off;
use crate::motion::UpAxis;
use crate::stats::{
    MODEL_EXTENSION, MotionModel, Walk, WalkModels, WalkParams, ground_point, load_model,
    synthesize_walk, write_take,
};

#[derive(clap::Args, Debug)]
pub struct SynthesizeArgs {
    /// A folder of model files written by `build` (its stance-step primitives).
    pub models: PathBuf,
    /// Ground waypoints in the models' file units, e.g. "0,0 0,500 500,500" (X,Z for Y-up data;
    /// the ground axes of the up axis otherwise). The walk starts at the first, facing the
    /// second.
    #[arg(long, allow_hyphen_values = true)]
    pub path: String,
    /// The BVH file to write.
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
}

/// Parses `"X,Z X,Z …"` into ground points of `up`.
pub fn parse_path(text: &str, up: UpAxis) -> Result<Vec<DVec3>, String> {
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
                    format!(
                        "--path: waypoint {} `{pair}`: expected {axes} (two numbers)",
                        i + 1
                    )
                })?;
            match v[..] {
                [a, b] if a.is_finite() && b.is_finite() => Ok(ground_point(up, a, b)),
                _ => Err(format!(
                    "--path: waypoint {} `{pair}`: expected {axes} (two finite numbers)",
                    i + 1
                )),
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    if points.len() < 2 {
        return Err(format!(
            "--path: at least 2 waypoints are needed (`{axes} {axes} …`), got {}",
            points.len()
        ));
    }
    Ok(points)
}

/// Every model file in `dir`, sorted by file name.
pub fn load_models(dir: &Path) -> Result<Vec<(PathBuf, MotionModel)>, String> {
    let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == MODEL_EXTENSION))
        .collect();
    paths.sort();
    if paths.is_empty() {
        return Err(format!("{}: no .{MODEL_EXTENSION} files", dir.display()));
    }
    paths
        .into_iter()
        .map(|p| {
            load_model(&p)
                .map(|m| (p.clone(), m))
                .map_err(|e| e.to_string())
        })
        .collect()
}

/// The step models of a walk: `sequence` by name, or the folder's stance steps.
pub fn walk_models<'a>(
    models: &'a [(PathBuf, MotionModel)],
    sequence: &[String],
    dir: &Path,
) -> Result<WalkModels<'a>, String> {
    let names: Vec<&str> = models.iter().map(|(_, m)| m.name.as_str()).collect();
    if sequence.is_empty() {
        let all: Vec<&MotionModel> = models.iter().map(|(_, m)| m).collect();
        let walk = WalkModels::from_models(&all);
        if walk.cycle.is_empty() {
            return Err(format!(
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
                    format!(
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
pub fn walk_json(walk: &Walk) -> serde_json::Value {
    serde_json::json!({
        "steps": walk.steps,
        "waypoint_errors": walk.waypoint_errors,
        "warnings": walk.warnings,
        "frames": walk.take.num_frames(),
        "seconds": walk.seconds,
    })
}

pub fn run(args: &SynthesizeArgs) -> CliResult {
    let models = load_models(&args.models)?;
    let walk_models = walk_models(&models, &args.sequence, &args.models)?;
    let skeleton = &walk_models.cycle[0].skeleton;
    let path = parse_path(&args.path, skeleton.up)?;
    let params = WalkParams {
        seed: args.seed,
        foot_lock: args.foot_lock,
        ..WalkParams::default()
    };
    let walk = synthesize_walk(&walk_models, &path, &params, &crate::progress::NoProgress)?;
    for w in &walk.warnings {
        eprintln!("warning: {w}");
    }
    write_take(&walk.take, &args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&walk_json(&walk))?);
    } else {
        println!(
            "wrote {}: {} steps, {} frames ({:.1} s of motion) in {:.3} s; largest waypoint error {:.2} file units",
            args.out.display(),
            walk.steps.len(),
            walk.take.num_frames(),
            walk.take.num_frames() as f64 * walk.take.frame_time,
            walk.seconds,
            walk.waypoint_errors.iter().fold(0.0f64, |a, b| a.max(*b))
        );
    }
    Ok(())
}
