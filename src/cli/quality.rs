//! `motion-atlas quality`: how written takes move, alone or against their captures.

use std::path::{Path, PathBuf};

use super::CliResult;
use crate::analysis::{
    CaptureFigures, MotionQuality, Peaks, QualityParams, TakeMotion, capture_figures,
};
use crate::bvh::Bvh;
use crate::motion::Take;

#[derive(clap::Args, Debug)]
pub struct QualityArgs {
    /// BVH files to measure.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// The captures to compare against (their pooled figures, the ratios, and their largest
    /// acceleration as the pop threshold).
    #[arg(long, num_args = 1.., value_name = "FILE.bvh")]
    pub capture: Vec<PathBuf>,
    /// The feet as `LEFT,RIGHT` joint names (default: found by name).
    #[arg(long, value_delimiter = ',', num_args = 1, value_name = "L,R")]
    pub feet: Option<Vec<String>>,
    /// Print JSON (keys in docs/cli.md and docs/method.md, "Motion quality").
    #[arg(long)]
    pub json: bool,
}

/// The JSON document `quality --json` prints.
#[derive(serde::Serialize)]
struct Report<'a> {
    files: &'a [MotionQuality],
    captures: Option<&'a CaptureFigures>,
}

pub fn run(args: &QualityArgs) -> CliResult {
    let mut params = QualityParams::default();
    if let Some(feet) = &args.feet {
        let [left, right] = <[String; 2]>::try_from(feet.clone()).map_err(|_| {
            anyhow::anyhow!(
                "--feet expects two joint names, LEFT,RIGHT; got {}",
                feet.join(",")
            )
        })?;
        params.feet = Some([left, right]);
    }
    let captures = args
        .capture
        .iter()
        .map(|p| Ok((p.display().to_string(), TakeMotion::measure(&read(p)?))))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let figures = if captures.is_empty() {
        None
    } else {
        Some(capture_figures(&captures, &params)?)
    };
    let mut reports = Vec::with_capacity(args.files.len());
    for path in &args.files {
        let motion = TakeMotion::measure(&read(path)?);
        let against = figures.as_ref().map(|(f, cm)| (f, *cm));
        reports.push(motion.quality(&path.display().to_string(), &params, against)?);
    }
    if args.json {
        let report = Report {
            files: &reports,
            captures: figures.as_ref().map(|(f, _)| f),
        };
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    if let Some((c, _)) = &figures {
        println!(
            "captures: {} files, {} frames ({})",
            c.files, c.frames, c.units
        );
        print_peaks("speed", "/s", &c.speed, None);
        print_peaks("acceleration", "/s²", &c.acceleration, None);
        if let Some(s) = &c.skate {
            println!(
                "  foot skate    {:.4} per contact frame, {:.1} % fast ({} contact frames)",
                s.mean_slide,
                100.0 * s.fast_share,
                s.contact_frames
            );
        }
    }
    for r in &reports {
        print_report(r);
    }
    Ok(())
}

fn read(path: &Path) -> anyhow::Result<Take> {
    let bvh = Bvh::from_path(path)?;
    Take::from_bvh(&bvh).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

fn print_peaks(name: &str, per: &str, p: &Peaks, ratio: Option<(f64, f64)>) {
    let at = match &p.max_file {
        Some(file) => format!("{}, {file} frame {}", p.max_joint, p.max_frame),
        None => format!("{}, frame {}", p.max_joint, p.max_frame),
    };
    let ratio = ratio.map_or(String::new(), |(a, b)| {
        format!("  [{a:.2}× / {b:.2}× the captures']")
    });
    println!(
        "  {name:<13} p50 {:.1}  p99 {:.1}  max {:.1} units{per} ({at}){ratio}",
        p.p50, p.p99, p.max
    );
}

fn print_report(r: &MotionQuality) {
    println!(
        "{}: {} frames at {:.2} fps ({})",
        r.file, r.frames, r.fps, r.units
    );
    let ratios = r.ratios.as_ref();
    print_peaks(
        "speed",
        "/s",
        &r.speed,
        ratios.map(|q| (q.speed_p99, q.speed_max)),
    );
    print_peaks(
        "acceleration",
        "/s²",
        &r.acceleration,
        ratios.map(|q| (q.acceleration_p99, q.acceleration_max)),
    );
    match &r.skate {
        Some(s) => println!(
            "  foot skate    {:.4} per contact frame, {:.1} % fast ({}, {}; {} contact frames)",
            s.mean_slide,
            100.0 * s.fast_share,
            s.feet[0],
            s.feet[1],
            s.contact_frames
        ),
        None => println!("  foot skate    no feet found (name them with --feet L,R)"),
    }
    let listed: Vec<String> = r
        .pops
        .iter()
        .take(10)
        .map(|p| format!("frame {} {} {:.0}", p.frame, p.joint, p.value))
        .collect();
    let more = r.pops.len().saturating_sub(listed.len());
    println!(
        "  pops          {} above {:.0} units/s²{}{}",
        r.pops.len(),
        r.pop_threshold,
        if listed.is_empty() {
            String::new()
        } else {
            format!(": {}", listed.join(", "))
        },
        if more > 0 {
            format!(" and {more} more")
        } else {
            String::new()
        }
    );
    let rest: Vec<String> = r
        .rest
        .iter()
        .map(|s| format!("{}..{} ({:.2} s)", s.start, s.end, s.seconds))
        .collect();
    println!(
        "  at rest       {}",
        if rest.is_empty() {
            "none".to_string()
        } else {
            rest.join(" ")
        }
    );
}
