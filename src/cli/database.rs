//! `build-db` and `export-npz`.

use std::path::PathBuf;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

use super::CliResult;
use crate::database::{
    CacheOutcome, DatabaseConfig, PreparedDatabase, Progress, default_cache_dir, load_or_build,
    write_npz,
};

#[derive(clap::Args, Debug, Default)]
pub struct CacheArgs {
    /// Folder of the prepared-database cache (default: ~/.cache/motion-atlas).
    #[arg(long)]
    pub cache_dir: Option<PathBuf>,
    /// Build from the sources even if a cache exists (and do not write one).
    #[arg(long)]
    pub no_cache: bool,
}

#[derive(clap::Args, Debug)]
pub struct BuildDbArgs {
    /// A database description (TOML).
    pub db: PathBuf,
    #[command(flatten)]
    pub cache: CacheArgs,
}

#[derive(clap::Args, Debug)]
pub struct ExportNpzArgs {
    /// A database description (TOML).
    pub db: PathBuf,
    /// The primitive to export.
    #[arg(long)]
    pub primitive: String,
    /// Output `.npz` file.
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub cache: CacheArgs,
}

/// Draws an indicatif bar on a terminal (hidden otherwise).
pub struct BarProgress {
    bar: ProgressBar,
}

impl BarProgress {
    pub fn new() -> BarProgress {
        let bar = ProgressBar::new(1);
        bar.set_style(
            ProgressStyle::with_template("{spinner} {msg:32} [{bar:30}] {pos}/{len} {elapsed}")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        BarProgress { bar }
    }

    /// A bar inside a group of bars drawn together (parallel builds), labelled `name`.
    pub fn in_group(group: &indicatif::MultiProgress, name: &str) -> BarProgress {
        let bar = group.add(ProgressBar::new(1));
        bar.set_style(
            ProgressStyle::with_template("{prefix:24} {msg:10} [{bar:30}] {pos}/{len} {elapsed}")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        bar.set_prefix(name.to_string());
        BarProgress { bar }
    }

    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Progress for BarProgress {
    fn report(&self, stage: &str, done: usize, total: usize) {
        self.bar.set_message(stage.to_string());
        self.bar.set_length(total as u64);
        self.bar.set_position(done as u64);
    }
}

/// Loads (from cache) or builds a database, with a progress bar.
pub fn prepare(
    db: &std::path::Path,
    cache: &CacheArgs,
) -> Result<(PreparedDatabase, CacheOutcome), Box<dyn std::error::Error>> {
    let config = DatabaseConfig::from_path(db)?;
    let dir = (!cache.no_cache).then(|| cache.cache_dir.clone().unwrap_or_else(default_cache_dir));
    let progress = BarProgress::new();
    let result = load_or_build(&config, dir.as_deref(), &progress);
    progress.finish();
    Ok(result?)
}

pub fn build_db(args: &BuildDbArgs) -> CliResult {
    let started = Instant::now();
    let (db, outcome) = prepare(&args.db, &args.cache)?;
    println!("database {}", db.name);
    println!(
        "{:<24} {:>6} {:>7} {:>4} {:>7}  skeleton",
        "primitive", "clips", "frames", "K", "seconds"
    );
    for p in &db.primitives {
        let sk = &p.skeleton;
        println!(
            "{:<24} {:>6} {:>7} {:>4} {:>7.3}  {} joints, root {}, {} up, units {}, {:.1} fps",
            p.name,
            p.num_clips(),
            p.frames,
            p.basis_size,
            p.build_seconds,
            sk.num_joints(),
            sk.joints[0].name,
            sk.up.name(),
            sk.units.short_name(),
            p.fps()
        );
    }
    match outcome {
        CacheOutcome::Hit(f) => println!("loaded from cache {}", f.display()),
        CacheOutcome::Built(f) => println!("built and cached in {}", f.display()),
        CacheOutcome::BuiltNotCached(why) => println!("built (cache not written: {why})"),
        CacheOutcome::Disabled => println!("built (cache disabled)"),
    }
    println!("total {:.3} s", started.elapsed().as_secs_f64());
    Ok(())
}

pub fn export_npz(args: &ExportNpzArgs) -> CliResult {
    let (db, _) = prepare(&args.db, &args.cache)?;
    let p = db.primitive(&args.primitive)?;
    write_npz(p, &args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    println!(
        "wrote {}: {} clips × {} frames × {} dims, {} joints",
        args.out.display(),
        p.num_clips(),
        p.frames,
        p.dims,
        p.skeleton.num_joints()
    );
    Ok(())
}
