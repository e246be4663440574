use std::path::PathBuf;

use serde::Serialize;

use super::CliResult;
use crate::bvh::Bvh;
use crate::motion::{Take, Units, UpAxis};

#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// BVH files.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Print one JSON array instead of text.
    #[arg(long)]
    pub json: bool,
    /// Override the detected units (m, cm, mm, in, cmu).
    #[arg(long)]
    pub units: Option<String>,
    /// Override the detected up axis (x, y, z).
    #[arg(long)]
    pub up: Option<String>,
}

/// What `info` reports about one file.
#[derive(Serialize, Debug)]
pub struct FileInfo {
    pub file: String,
    pub joints: usize,
    pub end_sites: usize,
    pub channels: usize,
    pub frames: usize,
    pub fps: f64,
    pub duration_s: f64,
    pub units: &'static str,
    pub cm_per_unit: Option<f64>,
    pub up_axis: &'static str,
    pub height: f64,
    pub root: String,
    pub varying_translation_joints: Vec<String>,
}

pub fn run(args: &InfoArgs) -> CliResult {
    let units =
        match &args.units {
            Some(u) => Some(Units::from_short_name(u).ok_or_else(|| {
                anyhow::anyhow!("--units: `{u}` is not one of m, cm, mm, in, cmu")
            })?),
            None => None,
        };
    let up = match &args.up {
        Some(u) => Some(
            UpAxis::from_name(u).ok_or_else(|| anyhow::anyhow!("--up: `{u}` is not x, y or z"))?,
        ),
        None => None,
    };
    let mut infos = Vec::new();
    for path in &args.files {
        let bvh = Bvh::from_path(path)?;
        let take = Take::from_bvh(&bvh).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let sk = &take.skeleton;
        let units = units.unwrap_or(sk.units);
        let up = up.unwrap_or(sk.up);
        infos.push(FileInfo {
            file: path.display().to_string(),
            joints: sk.num_joints(),
            end_sites: sk.end_sites.len(),
            channels: bvh.num_channels,
            frames: bvh.num_frames(),
            fps: bvh.fps(),
            duration_s: bvh.num_frames() as f64 * bvh.frame_time,
            units: units.short_name(),
            cm_per_unit: units.cm_per_unit(),
            up_axis: up.name(),
            height: sk.height,
            root: sk.joints[0].name.clone(),
            varying_translation_joints: take
                .varying_joint_names()
                .into_iter()
                .map(String::from)
                .collect(),
        });
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&infos)?);
    } else {
        for i in &infos {
            println!("{}", i.file);
            println!("  root          {}", i.root);
            println!("  joints        {} (+{} End Sites)", i.joints, i.end_sites);
            println!("  channels      {}", i.channels);
            println!(
                "  frames        {} at {:.3} fps ({:.2} s)",
                i.frames, i.fps, i.duration_s
            );
            let cm = i
                .cm_per_unit
                .map(|c| format!(", {:.1} cm", i.height * c))
                .unwrap_or_default();
            println!("  height        {:.3} units{cm}", i.height);
            println!("  units (guess) {}", i.units);
            println!("  up axis       {}", i.up_axis);
            if !i.varying_translation_joints.is_empty() {
                println!(
                    "  varying translation channels: {}",
                    i.varying_translation_joints.join(", ")
                );
            }
        }
    }
    Ok(())
}
