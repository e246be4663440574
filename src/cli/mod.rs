//! The command-line interface. Every subcommand is a thin wrapper over library calls, so
//! what the CLI does can be scripted and tested.

mod bench;
mod database;
mod evaluate;
mod evaluate_npz;
mod export;
mod gplvm;
mod info;
mod latent;
mod model;
mod npz;
mod positions;
mod quality;
mod reduction_args;
mod retarget;
mod segment;
mod sfpca_start;
mod walk;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Build, compare and sample statistical models of human motion capture.
#[derive(Parser, Debug)]
#[command(name = "motion-atlas", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Print joints, channels, frames, fps, units and up-axis guess of BVH files.
    Info(info::InfoArgs),
    /// Print world joint positions as CSV `frame,joint,x,y,z` (file units, End Sites excluded).
    Positions(positions::PositionsArgs),
    /// How BVH files move: joint speed and acceleration, foot skate, pops, rest; against captures.
    Quality(quality::QualityArgs),
    /// Detect foot contacts and stance steps in a locomotion file.
    Segment(segment::SegmentArgs),
    /// Prepare a motion database (cut, align, fit splines); cached on disk.
    BuildDb(database::BuildDbArgs),
    /// Export one prepared primitive as a numpy .npz.
    ExportNpz(database::ExportNpzArgs),
    /// Reconstruction error vs dims per method on training and held-out clips (Fig. 3).
    Evaluate(evaluate::EvaluateArgs),
    /// FPCA / normalized FPCA / SFPCA errors on an exported .npz (for side-by-side runs).
    EvaluateNpz(evaluate_npz::EvaluateNpzArgs),
    /// t-SNE maps of each method's latent space with k-NN agreement and trustworthiness (Fig. 4).
    Latent(latent::LatentArgs),
    /// Build a motion model (reduction, temporal model, GMM) per primitive into model files.
    Build(model::BuildArgs),
    /// Sample clips from a model file (random, explicit latent or constrained) as BVH.
    Sample(model::SampleArgs),
    /// A walk along a ground path from the stance-step models of a folder, as one BVH.
    Synthesize(walk::SynthesizeArgs),
    /// Move a take onto another rig (the animator's character), as BVH or glTF.
    Retarget(retarget::RetargetArgs),
    /// Write the built-in demo database (procedural BVH files + demo.toml) into a folder.
    Demo(DemoArgs),
    /// Open the desktop explorer on a database (TOML), a folder or BVH files, or a model file (default: the demo).
    Gui(GuiArgs),
    /// Measure the hot paths and print figures.
    Bench(bench::BenchArgs),
}

/// Runs the CLI with the process arguments.
pub fn main() -> ExitCode {
    quiet_on_closed_pipe();
    let args: Vec<String> = std::env::args_os()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    let cli = match Cli::try_parse_from(&args) {
        Ok(cli) => cli,
        Err(error) => match sfpca_start::replaced_flag(&args) {
            Some(replaced) => {
                eprintln!("error: {replaced}");
                return ExitCode::from(2);
            }
            None => error.exit(),
        },
    };
    let result = match cli.command {
        None => gui(&GuiArgs { paths: Vec::new() }),
        Some(Command::Gui(args)) => gui(&args),
        Some(Command::Demo(args)) => demo(&args),
        Some(Command::Info(args)) => info::run(&args),
        Some(Command::Positions(args)) => positions::run(&args),
        Some(Command::Quality(args)) => quality::run(&args),
        Some(Command::Segment(args)) => segment::run(&args),
        Some(Command::BuildDb(args)) => database::build_db(&args),
        Some(Command::ExportNpz(args)) => database::export_npz(&args),
        Some(Command::Evaluate(args)) => evaluate::run(&args),
        Some(Command::EvaluateNpz(args)) => evaluate_npz::run(&args),
        Some(Command::Latent(args)) => latent::run(&args),
        Some(Command::Build(args)) => model::build(&args),
        Some(Command::Sample(args)) => model::sample(&args),
        Some(Command::Synthesize(args)) => walk::run(&args),
        Some(Command::Retarget(args)) => retarget::run(&args),
        Some(Command::Bench(args)) => bench::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of our output went away (`… | head`): nothing left to say.
        Err(e)
            if e.downcast_ref::<std::io::Error>()
                .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe) =>
        {
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `motion-atlas segment FILE | head`: when the reader closes the pipe, `println!` panics with
/// a broken pipe; exit quietly (status 0) instead of printing the panic. (Commands that write
/// through `writeln!` return the error instead, and `main` ends quietly on it.)
fn quiet_on_closed_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let message = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if message.starts_with("failed printing to stdout") && message.contains("Broken pipe") {
            std::process::exit(0);
        }
        default(info);
    }));
}

#[derive(clap::Args, Debug)]
pub struct GuiArgs {
    /// A database description (.toml), a folder of BVH files, or BVH files.
    pub paths: Vec<std::path::PathBuf>,
}

#[cfg(not(feature = "gui"))]
fn gui(_: &GuiArgs) -> CliResult {
    Err(anyhow::Error::msg(
        "this build has no explorer window (built without the `gui` feature); \
         rebuild with default features",
    ))
}

#[cfg(feature = "gui")]
fn gui(args: &GuiArgs) -> CliResult {
    use crate::app::DataSource;
    let source = DataSource::from_paths(&args.paths);
    Ok(crate::app::run(source)?)
}

#[derive(clap::Args, Debug)]
pub struct DemoArgs {
    /// Output folder (default: the cache's demo folder, which the app uses).
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
}

fn demo(args: &DemoArgs) -> CliResult {
    let dir = args
        .out
        .clone()
        .unwrap_or_else(crate::demo::default_demo_dir);
    let toml = crate::demo::write_demo_database(&dir)
        .map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
    println!("wrote {}", toml.display());
    Ok(())
}

/// A CLI failure: a message for the user.
pub type CliResult = anyhow::Result<()>;

/// The largest number of latent dimensions a list may name.
pub const MAX_DIMS: usize = 10_000;

/// A list of numbers of latent dimensions: `1,2,5,10`, `1..30` (inclusive) or both mixed,
/// e.g. `1..5,10,20`. Sorted, without repeats.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DimsList(pub Vec<usize>);

impl std::str::FromStr for DimsList {
    type Err = anyhow::Error;

    fn from_str(s: &str) -> anyhow::Result<DimsList> {
        let number = |t: &str| {
            t.trim()
                .parse::<usize>()
                .ok()
                .filter(|&n| n >= 1)
                .ok_or_else(|| anyhow::anyhow!("`{t}` is not a number of dimensions ≥ 1"))
        };
        let mut dims = Vec::new();
        for part in s.split(',').filter(|p| !p.trim().is_empty()) {
            match part.split_once("..") {
                Some((a, b)) => {
                    let (a, b) = (number(a)?, number(b.trim_start_matches('='))?);
                    if a > b {
                        return Err(anyhow::anyhow!("empty range `{part}`"));
                    }
                    if b > MAX_DIMS {
                        return Err(anyhow::anyhow!(
                            "range `{part}`: at most {MAX_DIMS} dimensions are supported"
                        ));
                    }
                    dims.extend(a..=b);
                }
                None => dims.push(number(part)?),
            }
        }
        if dims.is_empty() {
            return Err(anyhow::Error::msg("no dimensions given"));
        }
        if let Some(&big) = dims.iter().max()
            && big > MAX_DIMS
        {
            return Err(anyhow::anyhow!(
                "{big} dimensions: at most {MAX_DIMS} are supported"
            ));
        }
        dims.sort_unstable();
        dims.dedup();
        Ok(DimsList(dims))
    }
}

#[cfg(test)]
mod tests {
    use super::DimsList;

    #[test]
    fn dims_lists_and_ranges_parse_and_bad_ones_say_why() {
        let p = |s: &str| s.parse::<DimsList>().map(|d| d.0);
        assert_eq!(p("1..4").unwrap(), vec![1, 2, 3, 4]);
        assert_eq!(p("10,2,1..3").unwrap(), vec![1, 2, 3, 10]);
        assert_eq!(p("5").unwrap(), vec![5]);
        assert!(
            p("0")
                .unwrap_err()
                .to_string()
                .contains("`0` is not a number of dimensions")
        );
        assert!(p("3..1").unwrap_err().to_string().contains("empty range"));
        assert!(p("a,2").unwrap_err().to_string().contains("`a`"));
        assert!(p("").unwrap_err().to_string().contains("no dimensions"));
        // Bounded before anything is allocated.
        assert!(
            p("1..4000000000")
                .unwrap_err()
                .to_string()
                .contains("at most 10000")
        );
        assert!(
            p("20000")
                .unwrap_err()
                .to_string()
                .contains("at most 10000")
        );
    }

    /// `bench paper-scale` takes `build`'s `--sfpca-start`, and its header names the choice.
    #[test]
    fn the_paper_scale_bench_takes_the_sfpca_start() {
        use clap::Parser as _;
        let start = |args: &[&str]| -> Result<&'static str, clap::Error> {
            let all = [&["motion-atlas", "bench", "paper-scale"], args].concat();
            match super::Cli::try_parse_from(all)?.command {
                Some(super::Command::Bench(bench)) => match bench.what {
                    super::bench::BenchWhat::PaperScale { sfpca_start, .. } => {
                        Ok(sfpca_start.label())
                    }
                    other => panic!("not paper-scale: {other:?}"),
                },
                other => panic!("not bench: {other:?}"),
            }
        };
        assert_eq!(start(&[]).unwrap(), "default");
        for name in ["single", "both", "oracle", "default"] {
            assert_eq!(start(&["--sfpca-start", name]).unwrap(), name);
        }
        let refused = start(&["--sfpca-start", "twice"]).unwrap_err().to_string();
        assert!(
            refused.contains("default, single, both, oracle"),
            "{refused}"
        );
    }
}
