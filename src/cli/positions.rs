use std::io::Write;
use std::path::PathBuf;

use super::CliResult;
use crate::bvh::Bvh;
use crate::motion::{Pose, Take};

#[derive(clap::Args, Debug)]
pub struct PositionsArgs {
    /// A BVH file.
    pub file: PathBuf,
    /// Comma-separated frame indices (default: all frames).
    #[arg(long, value_delimiter = ',')]
    pub frames: Option<Vec<usize>>,
}

pub fn run(args: &PositionsArgs) -> CliResult {
    let bvh = Bvh::from_path(&args.file)?;
    let take = Take::from_bvh(&bvh).map_err(|e| anyhow::anyhow!("{}: {e}", args.file.display()))?;
    let n = take.num_frames();
    let frames: Vec<usize> = match &args.frames {
        Some(f) => f.clone(),
        None => (0..n).collect(),
    };
    if let Some(&bad) = frames.iter().find(|&&f| f >= n) {
        return Err(anyhow::anyhow!(
            "{}: frame {bad} does not exist (the file has {n} frames, 0..{})",
            args.file.display(),
            n.saturating_sub(1)
        ));
    }
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    writeln!(out, "frame,joint,x,y,z")?;
    let mut pose = Pose::new(&take.skeleton);
    for f in frames {
        pose.compute(&take, f);
        for (joint, p) in take.skeleton.joints.iter().zip(&pose.positions) {
            writeln!(
                out,
                "{f},{},{:?},{:?},{:?}",
                csv_field(&joint.name),
                p.x,
                p.y,
                p.z
            )?;
        }
    }
    out.flush()?;
    Ok(())
}

/// Quotes a CSV field when it holds a comma or a quote.
fn csv_field(s: &str) -> std::borrow::Cow<'_, str> {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\"")).into()
    } else {
        s.into()
    }
}
