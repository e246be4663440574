//! `latent`: paper Fig. 4 on a primitive — t-SNE maps of each method's latent space coloured
//! by k-means++ labels, with k-NN label agreement and trustworthiness.

use std::fmt::Write as _;
use std::path::PathBuf;

use super::CliResult;
use super::database::{BarProgress, CacheArgs, prepare};
use crate::analysis::{LatentParams, latent_maps};
use crate::reduce::FunctionalSet;

#[derive(clap::Args, Debug)]
pub struct LatentArgs {
    /// The database description (TOML).
    pub db: PathBuf,
    #[arg(long)]
    pub primitive: String,
    /// Latent dimensions of every method.
    #[arg(long, default_value_t = 20)]
    pub dims: usize,
    /// k-means++ clusters for the labels.
    #[arg(long, default_value_t = 3)]
    pub clusters: usize,
    /// Label clips by k-means++ (`kmeans`) or by their source take's name without its
    /// number (`source`, e.g. the walking style).
    #[arg(long, default_value = "kmeans")]
    pub labels: String,
    #[arg(long, default_value_t = 30.0)]
    pub perplexity: f64,
    /// Neighbours for the scores.
    #[arg(long, default_value_t = 5)]
    pub k: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// CSV output `clip,method,label,x,y`; the scores go to `<stem>_scores.csv` beside it.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// PNG output: one panel per method.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    #[command(flatten)]
    pub reduction: super::reduction_args::ReductionArgs,
    #[command(flatten)]
    pub cache: CacheArgs,
}

/// The take a clip came from, without its trailing take number: `dataset-2_walk_active_003`
/// → `dataset-2_walk_active`.
pub fn source_group(source: &str) -> String {
    let stem = std::path::Path::new(source)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    match stem.rsplit_once('_') {
        Some((head, tail)) if tail.chars().all(|c| c.is_ascii_digit()) => head.to_string(),
        _ => stem,
    }
}

pub fn run(args: &LatentArgs) -> CliResult {
    let (db, _) = prepare(&args.db, &args.cache)?;
    let p = db.primitive(&args.primitive)?;
    let set = FunctionalSet::from_primitive(p, None);
    let mut params = LatentParams::new(args.dims, args.clusters);
    params.methods = args.reduction.method_params();
    params.perplexity = args.perplexity;
    params.neighbours = args.k;
    params.seed = args.seed;
    params.cache_dir = (!args.cache.no_cache).then(|| {
        args.cache
            .cache_dir
            .clone()
            .unwrap_or_else(crate::database::default_cache_dir)
    });
    let mut groups: Vec<String> = Vec::new();
    match args.labels.as_str() {
        "kmeans" => {}
        "source" => {
            let names: Vec<String> = p.clips.iter().map(|c| source_group(&c.source)).collect();
            for n in &names {
                if !groups.contains(n) {
                    groups.push(n.clone());
                }
            }
            params.labels = Some(
                names
                    .iter()
                    .map(|n| groups.iter().position(|g| g == n).expect("listed"))
                    .collect(),
            );
        }
        other => {
            return Err(anyhow::anyhow!(
                "--labels `{other}`: expected kmeans or source"
            ));
        }
    }
    let progress = BarProgress::new();
    let report = latent_maps(&set, &params, &progress);
    progress.finish();
    let report = report?;
    for (i, g) in groups.iter().enumerate() {
        let count = report.labels.iter().filter(|&&l| l == i).count();
        println!("label {i}: {g} ({count} clips)");
    }
    println!(
        "{:<6} {:>4} {:>14} {:>16} {:>8}",
        "method", "dims", "knn_agreement", "trustworthiness", "seconds"
    );
    let mut scores = String::from("method,dims,knn_agreement,trustworthiness,seconds\n");
    for m in &report.maps {
        println!(
            "{:<6} {:>4} {:>14.4} {:>16.4} {:>8.2}",
            m.method.name(),
            m.dims,
            m.knn_agreement,
            m.trustworthiness,
            m.seconds
        );
        writeln!(
            scores,
            "{},{},{:?},{:?},{:?}",
            m.method.name(),
            m.dims,
            m.knn_agreement,
            m.trustworthiness,
            m.seconds
        )?;
    }
    let chance: f64 = {
        let n = report.labels.len() as f64;
        let mut counts = std::collections::BTreeMap::new();
        for l in &report.labels {
            *counts.entry(*l).or_insert(0.0) += 1.0;
        }
        counts
            .values()
            .map(|c: &f64| (c / n) * ((c - 1.0) / (n - 1.0)))
            .sum()
    };
    println!("k-NN agreement by chance for these labels: {chance:.4}");
    if let Some(out) = &args.csv {
        let mut csv = String::from("clip,method,label,x,y\n");
        for m in &report.maps {
            for (i, [x, y]) in m.embedding.iter().enumerate() {
                writeln!(
                    csv,
                    "{},{},{},{x:?},{y:?}",
                    report.clips[i],
                    m.method.name(),
                    report.labels[i]
                )?;
            }
        }
        crate::fsio::write_atomic(out, csv.as_bytes())
            .map_err(|e| anyhow::anyhow!("{}: {e}", out.display()))?;
        let stem = out
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let scores_path = out.with_file_name(format!("{stem}_scores.csv"));
        crate::fsio::write_atomic(&scores_path, scores.as_bytes())
            .map_err(|e| anyhow::anyhow!("{}: {e}", scores_path.display()))?;
        println!("wrote {} and {}", out.display(), scores_path.display());
    }
    if let Some(out) = &args.plot {
        let title = format!(
            "{} / {}: {} clips, labels {}, perplexity {:.0}, k = {}",
            db.name,
            p.name,
            set.len(),
            args.labels,
            report.perplexity,
            report.neighbours
        );
        crate::plot::latent_maps_png(&report, &title, out)?;
        println!("wrote {}", out.display());
    }
    Ok(())
}
