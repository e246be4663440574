//! `build-db` and `export-npz`.

use std::path::PathBuf;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

use super::CliResult;
use crate::database::{
    CacheOutcome, DatabaseConfig, FolderParams, PreparedDatabase, Primitive, Progress, Rule,
    build_folder, default_cache_dir, load_or_build, write_npz,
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
    /// A database description (TOML), or a folder of BVH files (grouped by skeleton).
    pub db: PathBuf,
    /// How a folder's files are cut: `whole` (each file one clip) or `steps` (stance steps by
    /// side and direction). Folders only [default: whole].
    #[arg(long, value_parser = ["whole", "steps"])]
    pub rule: Option<String>,
    /// Print the result as JSON (groups, files and reasons for a folder).
    #[arg(long)]
    pub json: bool,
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
) -> anyhow::Result<(PreparedDatabase, CacheOutcome)> {
    let config = DatabaseConfig::from_path(db)?;
    let dir = (!cache.no_cache).then(|| cache.cache_dir.clone().unwrap_or_else(default_cache_dir));
    let progress = BarProgress::new();
    let result = load_or_build(&config, dir.as_deref(), &progress);
    progress.finish();
    Ok(result?)
}

pub fn build_db(args: &BuildDbArgs) -> CliResult {
    if args.db.is_dir() {
        return build_folder_db(args);
    }
    if args.rule.is_some() {
        return Err(anyhow::anyhow!(
            "{}: --rule applies to folders; a database description sets `rule` per primitive",
            args.db.display()
        ));
    }
    let started = Instant::now();
    let (db, outcome) = prepare(&args.db, &args.cache)?;
    if args.json {
        let json = serde_json::json!({
            "database": db.name,
            "primitives": db.primitives.iter().map(primitive_json).collect::<Vec<_>>(),
            "cache": cache_line(&outcome),
            "seconds": started.elapsed().as_secs_f64(),
        });
        println!("{}", serde_json::to_string_pretty(&json)?);
        return Ok(());
    }
    print_primitives(&db);
    println!("{}", cache_line(&outcome));
    println!("total {:.3} s", started.elapsed().as_secs_f64());
    Ok(())
}

fn cache_line(outcome: &CacheOutcome) -> String {
    match outcome {
        CacheOutcome::Hit(f) => format!("loaded from cache {}", f.display()),
        CacheOutcome::Built(f) => format!("built and cached in {}", f.display()),
        CacheOutcome::BuiltNotCached(why) => format!("built (cache not written: {why})"),
        CacheOutcome::Disabled => "built (cache disabled)".to_string(),
    }
}

fn primitive_json(p: &Primitive) -> serde_json::Value {
    serde_json::json!({
        "name": p.name,
        "clips": p.num_clips(),
        "frames": p.frames,
        "basis": p.basis_size,
        "joints": p.skeleton.num_joints(),
        "units": p.skeleton.units.short_name(),
        "fps": p.fps(),
        "seconds": p.build_seconds,
    })
}

/// `build-db FOLDER`: groups by skeleton, one set of primitives per group.
fn build_folder_db(args: &BuildDbArgs) -> CliResult {
    let started = Instant::now();
    let rule = match args.rule.as_deref() {
        Some("steps") => Rule::Steps,
        _ => Rule::Whole,
    };
    let params = FolderParams {
        rule,
        cache_dir: (!args.cache.no_cache).then(|| {
            args.cache
                .cache_dir
                .clone()
                .unwrap_or_else(default_cache_dir)
        }),
        ..FolderParams::default()
    };
    let progress = BarProgress::new();
    let result = build_folder(std::slice::from_ref(&args.db), &params, &progress);
    progress.finish();
    let folder = result?;
    let report = &folder.report;
    let groups: Vec<serde_json::Value> = report
        .scan
        .groups
        .iter()
        .enumerate()
        .map(|(g, group)| {
            let prims: Vec<&Primitive> = report
                .group_primitives(g)
                .into_iter()
                .map(|p| &folder.db.primitives[p])
                .collect();
            let files: Vec<serde_json::Value> = group
                .files
                .iter()
                .zip(&report.file_clips[g])
                .map(|(f, clips)| serde_json::json!({ "file": f.display().to_string(), "clips": clips }))
                .collect();
            serde_json::json!({
                "name": group.name,
                "root": group.root,
                "joints": group.joints,
                "units": group.units.short_name(),
                "names": group.family,
                "files": files,
                "primitives": prims.iter().map(|p| primitive_json(p)).collect::<Vec<_>>(),
                "empty_primitives": report.empty_primitives[g],
            })
        })
        .collect();
    let unplaced: Vec<serde_json::Value> = report
        .scan
        .unplaced
        .iter()
        .map(|u| serde_json::json!({ "file": u.file.display().to_string(), "reason": u.reason }))
        .collect();
    if args.json {
        let json = serde_json::json!({
            "folder": args.db.display().to_string(),
            "rule": args.rule.as_deref().unwrap_or("whole"),
            "groups": groups,
            "unplaced": unplaced,
            "seconds": started.elapsed().as_secs_f64(),
        });
        println!("{}", serde_json::to_string_pretty(&json)?);
        return Ok(());
    }
    println!("folder {}", args.db.display());
    for group in &report.scan.groups {
        println!(
            "group {:<24} {:>4} files, {} joints, root {}, units {}, {} names",
            group.name,
            group.files.len(),
            group.joints,
            group.root,
            group.units.short_name(),
            group.family
        );
    }
    print_primitives(&folder.db);
    for u in &report.scan.unplaced {
        println!("not used: {}: {}", u.file.display(), u.reason);
    }
    println!("total {:.3} s", started.elapsed().as_secs_f64());
    Ok(())
}

fn print_primitives(db: &PreparedDatabase) {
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
}

pub fn export_npz(args: &ExportNpzArgs) -> CliResult {
    let (db, _) = prepare(&args.db, &args.cache)?;
    let p = db.primitive(&args.primitive)?;
    write_npz(p, &args.out).map_err(|e| anyhow::anyhow!("{}: {e}", args.out.display()))?;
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
