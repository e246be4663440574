//! `motion-atlas bench …`: every benchmark's arguments and their dispatch; the benchmarks
//! themselves live in the files of this folder, one per hot path.

mod bounded;
mod database;
mod gplvm;
#[cfg(feature = "gui")]
mod gui;
mod model;
mod paper_scale;
mod retarget;
mod robustness;
mod scene;
mod sfpca;
mod walk;

use std::path::PathBuf;

use crate::cli::CliResult;

#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub what: BenchWhat,
}

#[derive(clap::Subcommand, Debug)]
pub enum BenchWhat {
    /// BVH parse throughput (MB/s) on the largest files, and parse + FK of a whole folder.
    Parse {
        /// Folder searched recursively for .bvh files.
        #[arg(default_value = "../shared/mocap")]
        dir: PathBuf,
        /// Repetitions of the throughput measurement.
        #[arg(long, default_value_t = 5)]
        repeat: usize,
    },
    /// Cold build of a database (no cache): best and mean wall time of several runs.
    BuildDb {
        /// A database description.
        #[arg(default_value = "assets/bandai-walk.toml")]
        db: PathBuf,
        #[arg(long, default_value_t = 3)]
        repeat: usize,
    },
    /// SFPCA on a primitive: time per objective evaluation (with and without gradient) and
    /// per full fit, with iterations and objective.
    Sfpca {
        #[arg(default_value = "assets/bandai-walk.toml")]
        db: PathBuf,
        #[arg(long, default_value = "walk_leftStance")]
        primitive: String,
        #[arg(long, default_value = "5,10")]
        dims: crate::cli::DimsList,
        #[arg(long, default_value_t = 20)]
        repeat: usize,
        /// Cost growth instead of fits: one objective + gradient evaluation on sets of these
        /// many clips (the primitive's clips repeated cyclically), e.g. `250,1000,4000`.
        #[arg(long, value_delimiter = ',')]
        clips: Vec<usize>,
    },
    /// Sampling throughput of an SFPCA model (no file output) and its held-out log-likelihood.
    Sample {
        #[arg(default_value = "assets/bandai-walk.toml")]
        db: PathBuf,
        #[arg(long, default_value = "walk_leftStance")]
        primitive: String,
        #[arg(long, default_value_t = 20)]
        dims: usize,
        #[arg(long, default_value_t = 20000)]
        n: usize,
        /// Also refit the held-out model's mixture with the screened search's first EM runs
        /// started from each of these counts of k-means++ clusterings (the default is 10),
        /// e.g. `10,1`: one held-out line each.
        #[arg(long, value_delimiter = ',')]
        kmeans_starts: Vec<usize>,
    },
    /// t-SNE of clustered points (10 Gaussian clusters); `--npy` also saves them for
    /// running another implementation on the same input.
    Tsne {
        #[arg(long, default_value_t = 1000)]
        points: usize,
        #[arg(long, default_value_t = 20)]
        dims: usize,
        #[arg(long, default_value_t = 30.0)]
        perplexity: f64,
        #[arg(long, default_value_t = 1000)]
        iterations: usize,
        #[arg(long)]
        npy: Option<PathBuf>,
    },
    /// Mixture fitting on clustered points: ms per EM iteration, one run, and the BIC search
    /// exhaustive and screened.
    Mixture {
        #[arg(long, default_value_t = 8000)]
        points: usize,
        #[arg(long, default_value_t = 20)]
        dims: usize,
        #[arg(long, default_value_t = 20)]
        components: usize,
        #[arg(long, default_value_t = 20)]
        iterations: usize,
        /// Also time the BIC search over 1..=components, exhaustive and screened (minutes).
        #[arg(long)]
        search: bool,
    },
    /// CPU time per UI frame (panels + viewport) with N animated skeletons of the demo.
    Gui {
        #[arg(long, default_value_t = 50)]
        skeletons: usize,
        #[arg(long, default_value_t = 300)]
        frames: usize,
        /// Clips in the gallery run (a square grid of samples).
        #[arg(long, default_value_t = 100)]
        gallery: usize,
        /// Also run the clips layout while a t-SNE of this many points runs in the background
        /// (frames paced at 60 Hz); 0 skips it.
        #[arg(long, default_value_t = 10000)]
        during_tsne: usize,
        /// Also run on this database (TOML), the primitive switched every `--switch-every`
        /// frames, paced at 60 Hz (e.g. the paper-scale database of `bench paper-scale`).
        #[arg(long)]
        database: Option<PathBuf>,
        #[arg(long, default_value_t = 30)]
        switch_every: usize,
        /// Also run on this stance-step database with a gallery of `--gallery` samples, the
        /// primitive and the gallery size switched every `--gallery-switch-every` frames
        /// ("none" skips it).
        #[arg(long, default_value = "assets/bandai-walk.toml")]
        gallery_database: String,
        #[arg(long, default_value_t = 10)]
        gallery_switch_every: usize,
        /// Also play the demo's first walk take on the built-in glTF character with this many
        /// mesh vertices (skinned on the GPU); 0 skips it.
        #[arg(long, default_value_t = 20000)]
        character_vertices: usize,
    },
    /// The paper's database size: a generated database of 10 primitives from the shared
    /// captures (replicated with perturbed rotations up to `--frames`), its `build-db` and
    /// FPCA, normalized FPCA and SFPCA models at 20 dims; seconds, clips and peak memory per
    /// stage, and cost against clips (250, 1,000, 4,000) on the largest primitive.
    PaperScale {
        #[arg(long, default_value_t = 1_920_000)]
        frames: usize,
        /// Where the generated captures and description go (written once, reused).
        #[arg(long, default_value = "target/paper-scale")]
        out: PathBuf,
        /// The shared captures.
        #[arg(long, default_value = "../shared/mocap")]
        mocap: PathBuf,
        /// How the SFPCA models' weight fits start, as `build`'s `--sfpca-start`.
        #[command(flatten)]
        sfpca_start: crate::cli::sfpca_start::SfpcaStartArgs,
    },
    /// A 10 m walk with a 90° turn on SFPCA stance-step models: time per step and per walk on
    /// one core, foot skating captured / unlocked / locked, waypoint errors.
    Walk {
        #[arg(default_value = "assets/bandai-walk-turn.toml")]
        db: PathBuf,
        /// Use these model files instead of building SFPCA models.
        #[arg(long)]
        models: Option<PathBuf>,
        #[arg(long, default_value_t = 10)]
        dims: usize,
        #[arg(long, default_value_t = 5)]
        repeat: usize,
    },
    /// A whole scene (start → about 6 m with two 90° turns → end → reach → stand 1 s) from
    /// scratch, then warm re-solves after moving the last waypoint by 20 cm and the reach
    /// target by 5 cm (20 times each), and a 16-step walk's: ms per solve on one core.
    Scene {
        /// A folder of model files, or a database to build SFPCA models (10 dims) of; default:
        /// the built-in demo.
        source: Option<PathBuf>,
        #[arg(long, default_value_t = 5)]
        repeat: usize,
    },
    /// DP-Bayesian GPLVM fits (the paper's baseline): objective, iterations, seconds and
    /// training joint error per dims.
    Gplvm {
        #[arg(default_value = "assets/bandai-walk.toml")]
        db: PathBuf,
        #[arg(long, default_value = "walk_leftStance")]
        primitive: String,
        #[arg(long, default_value = "2,5,10")]
        dims: crate::cli::DimsList,
        /// L-BFGS-B evaluations at most (the default fit's 1500; GPy's peer: 1000).
        #[arg(long, default_value_t = 1500)]
        max_iterations: usize,
        /// Also run GPy's peer (`gplvm_peer.py`) on the same clips, dims and budget, one BLAS
        /// thread, right after ours, and print both side by side with the speed-up. Python is
        /// `$MOTION_ATLAS_PYTHON` (else `python3`), the peer `$MOTION_ATLAS_GPLVM_PEER` (else
        /// `../shared/peer/gplvm_peer.py`).
        #[arg(long)]
        peer: bool,
        /// The peer's evaluation budget (default: its own, GPy's 1000).
        #[arg(long, requires = "peer", default_value_t = 1000)]
        peer_max_iterations: usize,
        /// Where both fits start: `standardized` (GPy's own start, the default) or `raw`.
        #[arg(long, default_value = "standardized", value_parser = crate::cli::model::parse_gplvm_init)]
        init: crate::reduce::gplvm::GplvmInit,
    },
    /// The bounded fits of large primitives, against fitting on every training clip: SFPCA
    /// weights on at most 1,000 clips (the default) or 500 (seconds, held-out joint error), and
    /// the mixture search screened (the default) or on a 2,000-point subset (an option), with
    /// tolerance variants (seconds, components, held-out log-likelihood).
    BoundedFits {
        db: PathBuf,
        #[arg(long)]
        primitive: String,
        #[arg(long, default_value_t = 20)]
        dims: usize,
        #[arg(long, default_value_t = 0.2)]
        test_fraction: f64,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Skip the SFPCA fit on all training clips (the mixture comparison only).
        #[arg(long, conflicts_with = "sfpca_only")]
        mixture_only: bool,
        /// The SFPCA comparison only (no mixtures).
        #[arg(long)]
        sfpca_only: bool,
        /// Instead of the SFPCA variants, one row per count: the default fit with the weights
        /// fitted on at most that many training clips, e.g. `1000,500`.
        #[arg(long, value_delimiter = ',', requires = "sfpca_only")]
        weight_clips: Vec<usize>,
        /// With `--weight-clips`: one row per count and per L-BFGS-B `factr` of this list
        /// (default: the fit's own, 1e7), e.g. `1e7,1e10`.
        #[arg(long, value_delimiter = ',', requires = "weight_clips")]
        factr: Vec<f64>,
        /// With `--mixture-only`: instead of the mixture variants, one row of the screened
        /// search per count of k-means++ clusterings that start each candidate's first EM run
        /// (default 10), e.g. `10,1`.
        #[arg(long, value_delimiter = ',', requires = "mixture_only")]
        kmeans_starts: Vec<usize>,
    },
    /// SFPCA's robustness to poor basins: every listed primitive on every 80/20 split and at
    /// every dims with the single start, the default and an oracle (both starts + 4 random,
    /// full runs), or any of `--fits`: objective, held-out joint error, evaluations and
    /// seconds per fit, then a summary against the oracle.
    SfpcaRobustness {
        db: PathBuf,
        /// Comma-separated (default: every primitive).
        #[arg(long, value_delimiter = ',')]
        primitives: Vec<String>,
        /// The split seeds.
        #[arg(long, value_delimiter = ',', default_value = "0,1,2")]
        seeds: Vec<u64>,
        /// Latent dims, e.g. `5,10,20` or `1..4`.
        #[arg(long, default_value = "20")]
        dims: crate::cli::DimsList,
        #[arg(long, default_value_t = 0.2)]
        test_fraction: f64,
        /// The fits (comma-separated).
        #[arg(
            long,
            value_enum,
            value_delimiter = ',',
            default_value = "single,default,oracle"
        )]
        fits: Vec<robustness::Fit>,
        /// The plan of the `study` fit.
        #[command(flatten)]
        study: robustness::StudyArgs,
    },
    /// Retargeting a take onto other rigs (ms per take and µs per frame, with and without
    /// the foot pins) and writing the result as BVH and as `.glb` (ms per file).
    Retarget {
        /// The take to retarget.
        #[arg(
            default_value = "../shared/mocap/bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh"
        )]
        take: PathBuf,
        /// The characters (default: the CMU, iClone and pymo rigs of `../shared/mocap`).
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "../shared/mocap/cmu-bvh11/131_01.bvh,../shared/mocap/cmu-iclone/002_01.bvh,../shared/mocap/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh"
        )]
        characters: Vec<PathBuf>,
        #[arg(long, default_value_t = 20)]
        repeat: usize,
    },
    /// Constrained synthesis time and accuracy, targets = training clips' end positions.
    Synthesis {
        #[arg(default_value = "assets/bandai-reach.toml")]
        db: PathBuf,
        #[arg(long, default_value = "reach_rightHand")]
        primitive: String,
        #[arg(long, default_value = "Hand_R")]
        joint: String,
        #[arg(long, default_value_t = 10)]
        dims: usize,
        #[arg(long, default_value_t = 20)]
        count: usize,
    },
}

pub fn run(args: &BenchArgs) -> CliResult {
    match &args.what {
        BenchWhat::Parse { dir, repeat } => database::bench_parse(dir, *repeat),
        BenchWhat::BuildDb { db, repeat } => database::bench_build_db(db, *repeat),
        BenchWhat::Sfpca {
            db,
            primitive,
            dims,
            repeat,
            clips,
        } => match clips.is_empty() {
            true => sfpca::bench_sfpca(db, primitive, &dims.0, *repeat),
            false => sfpca::bench_sfpca_growth(db, primitive, &dims.0, clips, *repeat),
        },
        BenchWhat::SfpcaRobustness {
            db,
            primitives,
            seeds,
            dims,
            test_fraction,
            fits,
            study,
        } => robustness::bench_sfpca_robustness(&robustness::RobustnessBench {
            db,
            primitives,
            seeds,
            dims: &dims.0,
            test_fraction: *test_fraction,
            fits,
            study: study.study()?,
        }),
        BenchWhat::BoundedFits {
            db,
            primitive,
            dims,
            test_fraction,
            seed,
            mixture_only,
            sfpca_only,
            weight_clips,
            factr,
            kmeans_starts,
        } => bounded::bench_bounded_fits(
            db,
            primitive,
            *dims,
            &bounded::BoundedRows {
                test_fraction: *test_fraction,
                seed: *seed,
                mixture_only: *mixture_only,
                sfpca_only: *sfpca_only,
                weight_clips: weight_clips.clone(),
                factr: factr.clone(),
                kmeans_starts: kmeans_starts.clone(),
            },
        ),
        BenchWhat::Gplvm {
            db,
            primitive,
            dims,
            max_iterations,
            peer,
            peer_max_iterations,
            init,
        } => gplvm::bench_gplvm(&gplvm::GplvmBench {
            db,
            primitive,
            dims: &dims.0,
            max_iterations: *max_iterations,
            init: *init,
            peer_max_iterations: peer.then_some(*peer_max_iterations),
        }),
        BenchWhat::Walk {
            db,
            models,
            dims,
            repeat,
        } => walk::bench_walk(db, models.as_deref(), *dims, *repeat),
        BenchWhat::Retarget {
            take,
            characters,
            repeat,
        } => retarget::bench_retarget(take, characters, *repeat),
        BenchWhat::Scene { source, repeat } => scene::bench_scene(source.as_deref(), *repeat),
        BenchWhat::Sample {
            db,
            primitive,
            dims,
            n,
            kmeans_starts,
        } => model::bench_sample(db, primitive, *dims, *n, kmeans_starts),
        BenchWhat::Tsne {
            points,
            dims,
            perplexity,
            iterations,
            npy,
        } => model::bench_tsne(*points, *dims, *perplexity, *iterations, npy.as_deref()),
        BenchWhat::Mixture {
            points,
            dims,
            components,
            iterations,
            search,
        } => model::bench_mixture(*points, *dims, *components, *iterations, *search),
        #[cfg(not(feature = "gui"))]
        BenchWhat::Gui { .. } => Err(anyhow::Error::msg(
            "bench gui needs the `gui` feature (a build with default features)",
        )),
        #[cfg(feature = "gui")]
        BenchWhat::Gui {
            skeletons,
            frames,
            gallery,
            during_tsne,
            database,
            switch_every,
            gallery_database,
            gallery_switch_every,
            character_vertices,
        } => gui::bench_gui(&gui::GuiBench {
            skeletons: *skeletons,
            frames: *frames,
            gallery: *gallery,
            during_tsne: *during_tsne,
            database: database.as_deref(),
            switch_every: *switch_every,
            gallery_database,
            gallery_switch_every: *gallery_switch_every,
            character_vertices: *character_vertices,
        }),
        BenchWhat::PaperScale {
            frames,
            out,
            mocap,
            sfpca_start,
        } => paper_scale::bench_paper_scale(*frames, out, mocap, sfpca_start),
        BenchWhat::Synthesis {
            db,
            primitive,
            joint,
            dims,
            count,
        } => model::bench_synthesis(db, primitive, joint, *dims, *count),
    }
}
