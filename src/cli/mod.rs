//! The command-line interface. Every subcommand is a thin wrapper over library calls, so
//! what the CLI does can be scripted and tested.

mod bench;
mod database;
mod evaluate;
mod info;
mod positions;
mod segment;

use std::process::ExitCode;

use clap::{CommandFactory, Parser, Subcommand};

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
    /// Detect foot contacts and stance steps in a locomotion file.
    Segment(segment::SegmentArgs),
    /// Prepare a motion database (cut, align, fit splines); cached on disk.
    BuildDb(database::BuildDbArgs),
    /// Export one prepared primitive as a numpy .npz.
    ExportNpz(database::ExportNpzArgs),
    /// FPCA / normalized FPCA / SFPCA errors on an exported .npz (for side-by-side runs).
    EvaluateNpz(evaluate::EvaluateNpzArgs),
    /// Measure the hot paths and print figures.
    Bench(bench::BenchArgs),
}

/// Runs the CLI with the process arguments.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        None => {
            // Until the desktop explorer lands, the bare command prints the help.
            let _ = Cli::command().print_long_help();
            Ok(())
        }
        Some(Command::Info(args)) => info::run(&args),
        Some(Command::Positions(args)) => positions::run(&args),
        Some(Command::Segment(args)) => segment::run(&args),
        Some(Command::BuildDb(args)) => database::build_db(&args),
        Some(Command::ExportNpz(args)) => database::export_npz(&args),
        Some(Command::EvaluateNpz(args)) => evaluate::run(&args),
        Some(Command::Bench(args)) => bench::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// A CLI failure: a message for the user.
pub type CliResult = Result<(), Box<dyn std::error::Error>>;
