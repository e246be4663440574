//! `build` (one motion model file per primitive) and `sample` (random, explicit or
//! constrained clips written as BVH).

use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::SeedableRng as _;

use super::CliResult;
use super::database::{BarProgress, CacheArgs, prepare};
use crate::progress::Progress;
use crate::reduce::{Method, SfpcaSelection};
use crate::stats::{
    Constraint, MODEL_EXTENSION, ModelParams, SynthesisParams, build_models, export_model_json,
    load_model, save_model, synthesize,
};

#[derive(clap::Args, Debug)]
pub struct BuildArgs {
    /// The database description (TOML).
    pub db: PathBuf,
    /// Reduction: fpca, nfpca, sfpca, pca or gplvm (the DP-BGPLVM; its mixture is over the
    /// latent means).
    #[arg(long, default_value = "sfpca", value_parser = parse_method)]
    pub method: Method,
    /// Spatial latent dimensions (capped at clips − 1).
    #[arg(long, default_value_t = 20)]
    pub dims: usize,
    /// SFPCA weights: `optimum` (the eq. 7 optimum, the paper's method) or `best` (best-of:
    /// whichever of the optimum, all-ones and normalization weights has the lowest mean joint
    /// distance on the training clips; labelled `sfpca-best`).
    #[arg(long, default_value = "optimum", value_parser = parse_selection)]
    pub sfpca_select: SfpcaSelection,
    #[command(flatten)]
    pub sfpca_start: super::sfpca_start::SfpcaStartArgs,
    /// Where the GPLVM starts: `standardized` (GPy's own start, the default) or `raw`.
    #[arg(long, default_value = "standardized", value_parser = parse_gplvm_init)]
    pub gplvm_init: crate::reduce::gplvm::GplvmInit,
    /// Output folder: one `<primitive>.mamodel` each.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write `<primitive>.json`.
    #[arg(long)]
    pub json: bool,
    /// Only these primitives (comma-separated; default all).
    #[arg(long, value_delimiter = ',')]
    pub primitive: Vec<String>,
    #[command(flatten)]
    pub cache: CacheArgs,
}

pub(super) fn parse_method(s: &str) -> anyhow::Result<Method> {
    Method::from_name(s)
        .ok_or_else(|| anyhow::anyhow!("unknown method `{s}` (fpca, nfpca, sfpca, pca, gplvm)"))
}

pub(super) fn parse_gplvm_init(s: &str) -> anyhow::Result<crate::reduce::gplvm::GplvmInit> {
    crate::reduce::gplvm::GplvmInit::from_name(s)
        .ok_or_else(|| anyhow::anyhow!("unknown GPLVM start `{s}` (standardized, raw)"))
}

pub(super) fn parse_selection(s: &str) -> anyhow::Result<SfpcaSelection> {
    SfpcaSelection::from_name(s)
        .ok_or_else(|| anyhow::anyhow!("unknown SFPCA selection `{s}` (optimum, best)"))
}

/// The model file of a primitive in a folder.
pub fn model_path(dir: &Path, primitive: &str) -> PathBuf {
    dir.join(format!("{primitive}.{MODEL_EXTENSION}"))
}

pub fn build(args: &BuildArgs) -> CliResult {
    let started = Instant::now();
    let (db, _) = prepare(&args.db, &args.cache)?;
    let mut skipped = Vec::new();
    let primitives: Vec<&crate::database::Primitive> = if args.primitive.is_empty() {
        // A primitive of one clip (a scarce start or end step) cannot make a model.
        db.primitives
            .iter()
            .filter(|p| {
                let enough = p.num_clips() >= 2;
                if !enough {
                    skipped.push(format!(
                        "warning: {}: {} clip; a model needs at least 2: skipped",
                        p.name,
                        p.num_clips()
                    ));
                }
                enough
            })
            .collect()
    } else {
        args.primitive
            .iter()
            .map(|n| db.primitive(n))
            .collect::<Result<_, _>>()?
    };
    std::fs::create_dir_all(&args.out)
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.out.display()))?;
    let group = indicatif::MultiProgress::new();
    let bars: Vec<BarProgress> = primitives
        .iter()
        .map(|p| BarProgress::in_group(&group, &p.name))
        .collect();
    let progress: Vec<&dyn Progress> = bars.iter().map(|b| b as &dyn Progress).collect();
    let mut params = ModelParams::new(args.method, args.dims);
    params.reduction.method = params.reduction.method.with_sfpca(|s| {
        s.selection = args.sfpca_select;
        args.sfpca_start.apply(s);
    });
    params.reduction.method = params
        .reduction
        .method
        .with_gplvm(|g| g.init = args.gplvm_init);
    let models = build_models(&primitives, &db.name, &params, &progress);
    bars.iter().for_each(BarProgress::finish);
    println!(
        "{:<24} {:<10} {:<13} {:>5} {:>6} {:>5} {:>10} {:>10} {:>10} {:>11} {:>12} {:>7}  file",
        "primitive",
        "method",
        "weights",
        "clips",
        "latent",
        "comps",
        "BIC",
        "AIC",
        "mean logL",
        "model bytes",
        "source bytes",
        "ratio"
    );
    let mut failures = Vec::new();
    let mut warnings = skipped;
    for (p, model) in primitives.iter().zip(models) {
        let model = match model {
            Ok(m) => m,
            Err(e) => {
                failures.push(format!("{}: {e}", p.name));
                continue;
            }
        };
        let path = model_path(&args.out, &p.name);
        let bytes = save_model(&model, &path)?;
        if args.json {
            export_model_json(&model, &path.with_extension("json"))?;
        }
        let ll = model.training_log_likelihoods();
        let chosen = model
            .gmm_scores
            .iter()
            .find(|s| s.components == model.gmm.components());
        let (bic, aic) = chosen.map_or((f64::NAN, f64::NAN), |s| (s.bic, s.aic));
        println!(
            "{:<24} {:<10} {:<13} {:>5} {:>3}+{:<2} {:>5} {:>10.1} {:>10.1} {:>10.3} {:>11} {:>12} {:>6.0}×  {}",
            p.name,
            model.reduction.name(),
            model.reduction.weight_source().name(),
            model.num_training_clips(),
            model.spatial_dims(),
            model.temporal.dims(),
            model.gmm.components(),
            bic,
            aic,
            ll.iter().sum::<f64>() / ll.len().max(1) as f64,
            bytes,
            model.source.bytes,
            model.compression_ratio(bytes),
            path.display()
        );
        if model.spatial_dims() < args.dims {
            warnings.push(format!(
                "warning: {}: {} clips allow at most {} latent dims (clips − 1): built at {} \
                 instead of {}, with a mixture of {} component(s)",
                p.name,
                model.num_training_clips(),
                model.num_training_clips().saturating_sub(1),
                model.spatial_dims(),
                args.dims,
                model.gmm.components()
            ));
        }
    }
    println!("total {:.3} s", started.elapsed().as_secs_f64());
    for w in &warnings {
        eprintln!("{w}");
    }
    if failures.is_empty() {
        Ok(())
    } else {
        Err(anyhow::Error::msg(failures.join("\n")))
    }
}

#[derive(clap::Args, Debug)]
pub struct SampleArgs {
    /// A model file written by `build`.
    pub model: PathBuf,
    /// Number of clips.
    #[arg(long, default_value_t = 1)]
    pub n: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder for the BVH files.
    #[arg(long)]
    pub out: PathBuf,
    /// Draw from this mixture component only.
    #[arg(long)]
    pub component: Option<usize>,
    /// Explicit latent coordinates in standard deviations, e.g. "0.5,-1" (the rest are 0).
    #[arg(long, allow_hyphen_values = true)]
    pub latent: Option<String>,
    /// Constraints `JOINT@FRAME=X,Y,Z[,QW,QX,QY,QZ]` (FRAME a number or `last`); repeatable.
    #[arg(long)]
    pub constrain: Vec<String>,
    /// Position tolerance of constraints in file units (default 0.5 cm).
    #[arg(long)]
    pub sigma: Option<f64>,
    /// Pin the stance foot (and any contact found on the clip) with two-bone IK.
    #[arg(long, default_value = "on", value_parser = parse_on_off, action = clap::ArgAction::Set)]
    pub foot_lock: bool,
    /// The files' format.
    #[arg(long, default_value = "bvh", value_parser = ["bvh", "glb"])]
    pub format: String,
    #[command(flatten)]
    pub character: super::export::CharacterOption,
    #[command(flatten)]
    pub output: super::export::OutputArgs,
}

/// `on` / `off`.
pub(super) fn parse_on_off(s: &str) -> anyhow::Result<bool> {
    match s {
        "on" => Ok(true),
        "off" => Ok(false),
        other => Err(anyhow::anyhow!("`{other}`: expected on or off")),
    }
}

/// Most clips one `sample` call writes.
const MAX_SAMPLES: usize = 100_000;

pub fn sample(args: &SampleArgs) -> CliResult {
    if args.n == 0 || args.n > MAX_SAMPLES {
        return Err(anyhow::anyhow!(
            "--n must be between 1 and {MAX_SAMPLES}, got {}",
            args.n
        ));
    }
    if args.latent.is_some() && args.n > 1 {
        return Err(anyhow::Error::msg(
            "--latent gives one clip; --n must be 1 with it (vary --latent instead)",
        ));
    }
    if args.latent.is_some() && !args.constrain.is_empty() {
        return Err(anyhow::Error::msg(
            "--latent and --constrain exclude each other (constrained synthesis chooses the latent)",
        ));
    }
    if args.component.is_some() && (args.latent.is_some() || !args.constrain.is_empty()) {
        return Err(anyhow::Error::msg(
            "--component picks the mixture component of random samples; it does not apply to \
             --latent or --constrain",
        ));
    }
    args.output.check()?;
    let character = args.character.load()?;
    let model = load_model(&args.model)?;
    std::fs::create_dir_all(&args.out)
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.out.display()))?;
    if let Some(c) = args.component
        && c >= model.gmm.components()
    {
        return Err(anyhow::anyhow!(
            "--component {c}: the model has {} components (0..{})",
            model.gmm.components(),
            model.gmm.components() - 1
        ));
    }
    let constraints: Vec<Constraint> = args
        .constrain
        .iter()
        .map(|c| Constraint::parse(c, &model))
        .collect::<Result<_, _>>()?;
    for i in 0..args.n {
        let seed = args.seed.wrapping_add(i as u64);
        let (clip, extra) = if !constraints.is_empty() {
            let params = SynthesisParams {
                seed,
                sigma_position: args.sigma,
                ..SynthesisParams::default()
            };
            let s = synthesize(&model, &constraints, &params)?;
            let errors: Vec<String> = s
                .position_errors
                .iter()
                .map(|e| format!("{e:.3}"))
                .collect();
            let extra = format!(
                "constraint error {} (file units), {} iterations, {:.3} s",
                errors.join(", "),
                s.iterations,
                s.seconds
            );
            (s.clip, extra)
        } else if let Some(text) = &args.latent {
            let units: Vec<f64> = text
                .split(',')
                .map(|v| v.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| {
                    anyhow::anyhow!("--latent `{text}`: expected comma-separated numbers")
                })?;
            if units.len() > model.latent_dims() || units.iter().any(|u| !u.is_finite()) {
                return Err(anyhow::anyhow!(
                    "--latent: at most {} finite values (the model's latent dimensions)",
                    model.latent_dims()
                ));
            }
            (model.decode(&model.latent_from_std(&units)), String::new())
        } else {
            let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
            (model.sample(&mut rng, args.component), String::new())
        };
        let path = args
            .out
            .join(format!("{}_{seed}.{}", model.name, args.format));
        let take = if args.foot_lock {
            model.foot_locked_take(&clip)
        } else {
            model.to_take(&clip)
        };
        let take = super::export::on_character(take, character.as_ref())?;
        let written = super::export::write_output(&take, &path, &args.output, character.as_ref())?;
        println!(
            "wrote {}: {} frames, component {}, log-likelihood {:.3} {extra}",
            path.display(),
            written.num_frames(),
            clip.component.map_or("-".to_string(), |c| c.to_string()),
            model.log_likelihood(&clip.latent),
        );
    }
    Ok(())
}
