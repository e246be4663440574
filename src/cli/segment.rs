use std::path::PathBuf;

use super::CliResult;
use crate::bvh::Bvh;
use crate::motion::{StepParams, Take, segment_steps};

#[derive(clap::Args, Debug)]
pub struct SegmentArgs {
    /// A BVH file of locomotion.
    pub file: PathBuf,
    /// Print JSON: {"fps", "left_foot", "right_foot", "left_contacts", "right_contacts", "steps"
    /// (each with its `kind`: start / cycle / end), "standing", "speed_threshold"}.
    #[arg(long)]
    pub json: bool,
    /// Left foot joint (default: found by name).
    #[arg(long)]
    pub left_foot: Option<String>,
    /// Right foot joint (default: found by name).
    #[arg(long)]
    pub right_foot: Option<String>,
}

pub fn run(args: &SegmentArgs) -> CliResult {
    let bvh = Bvh::from_path(&args.file)?;
    let take = Take::from_bvh(&bvh).map_err(|e| anyhow::anyhow!("{}: {e}", args.file.display()))?;
    let params = StepParams {
        left_foot: args.left_foot.clone(),
        right_foot: args.right_foot.clone(),
        ..StepParams::default()
    };
    let seg = segment_steps(&take, &params)
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.file.display()))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&seg)?);
        return Ok(());
    }
    println!("{} ({:.1} fps)", args.file.display(), seg.fps);
    for (name, foot, contacts) in [
        ("left", &seg.left_foot, &seg.left_contacts),
        ("right", &seg.right_foot, &seg.right_contacts),
    ] {
        let list: Vec<String> = contacts.iter().map(|(s, e)| format!("{s}..{e}")).collect();
        println!("  {name} contacts ({foot}): {}", list.join(" "));
    }
    let list: Vec<String> = seg
        .standing
        .iter()
        .map(|(s, e)| format!("{s}..{e} ({:.2} s)", (e - s) as f64 / seg.fps))
        .collect();
    println!(
        "  standing: {}",
        if list.is_empty() {
            "none".to_string()
        } else {
            list.join(" ")
        }
    );
    println!("  steps (side, start..end exclusive, seconds, kind, direction):");
    for s in &seg.steps {
        println!(
            "    {:<5} {:>5}..{:<5} {:.2} s  {:?}  {:?}",
            s.side.name(),
            s.start,
            s.end,
            (s.end - s.start) as f64 / seg.fps,
            s.kind,
            s.direction
        );
    }
    Ok(())
}
