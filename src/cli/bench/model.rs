//! Benchmarks of the statistical model: sampling throughput, constrained synthesis time, and
//! the held-out log-likelihood of the chosen mixture.

use std::path::Path;
use std::time::Instant;

use rand::SeedableRng as _;

use crate::analysis::train_test_split;
use crate::cli::CliResult;
use crate::cli::database::{CacheArgs, prepare};
use crate::progress::NoProgress;
use crate::reduce::{FunctionalSet, Method};
use crate::stats::{
    BicSearch, Constraint, FrameRef, ModelParams, MotionModel, SynthesisParams, select_by_bic_with,
    synthesize,
};

/// Sampling throughput (no file output) and held-out log-likelihood on a primitive; with
/// `kmeans_starts`, also the held-out log-likelihood of the mixture refitted with each count of
/// k-means++ clusterings starting the BIC search's first EM runs.
pub fn bench_sample(
    db: &Path,
    primitive: &str,
    dims: usize,
    n: usize,
    kmeans_starts: &[usize],
) -> CliResult {
    check_kmeans_starts(kmeans_starts)?;
    let (db, _) = prepare(db, &CacheArgs::default())?;
    let p = db.primitive(primitive)?;
    let t = Instant::now();
    let model = MotionModel::build(
        p,
        &db.name,
        &ModelParams::new(Method::Sfpca, dims),
        &NoProgress,
    )?;
    println!(
        "model {} ({} clips): SFPCA {} + temporal {} dims, {} components, built in {:.2} s",
        p.name,
        p.num_clips(),
        model.spatial_dims(),
        model.temporal.dims(),
        model.gmm.components(),
        t.elapsed().as_secs_f64()
    );
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
    let mut frames = 0usize;
    let t = Instant::now();
    for _ in 0..n {
        frames += model.sample(&mut rng, None).num_frames;
    }
    let s = t.elapsed().as_secs_f64();
    println!(
        "sampling: {n} clips in {s:.3} s on one thread: {:.0} clips/s ({:.1} µs per clip, {:.1} frames mean)",
        n as f64 / s,
        1e6 * s / n as f64,
        frames as f64 / n as f64
    );
    // Held-out likelihood: the whole model (reduction, warps, mixture) fitted on 80 %.
    let (train, test) = train_test_split(p.num_clips(), 0.2, 0);
    let held = MotionModel::build(
        &p.subset(&train),
        &db.name,
        &ModelParams::new(Method::Sfpca, dims),
        &NoProgress,
    )?;
    let test_set = FunctionalSet::from_primitive(p, Some(&test));
    let test_latent: Vec<Vec<f64>> = test
        .iter()
        .enumerate()
        .map(|(j, &i)| held.encode(test_set.clip(j), &p.clips[i].warp))
        .collect();
    let report = |label: &str, model: &MotionModel, seconds: Option<f64>| {
        let lls: Vec<f64> = test_latent
            .iter()
            .map(|x| model.log_likelihood(x))
            .collect();
        let train_ll = model.training_log_likelihoods();
        println!(
            "held-out{label}: {} components by BIC on {} training clips; mean log-likelihood {:.3} on {} held-out clips (training {:.3}){}",
            model.gmm.components(),
            train.len(),
            lls.iter().sum::<f64>() / lls.len().max(1) as f64,
            test.len(),
            train_ll.iter().sum::<f64>() / train_ll.len().max(1) as f64,
            seconds.map_or(String::new(), |s| format!(", mixture search {s:.2} s"))
        );
    };
    report("", &held, None);
    let d = held.latent_dims();
    let range = held.params.component_range(train.len(), d);
    for &starts in kmeans_starts {
        let search = BicSearch {
            first_kmeans_starts: starts,
            ..BicSearch::default()
        };
        let t = Instant::now();
        let selection = select_by_bic_with(
            &held.training_latent,
            d,
            range.clone(),
            &held.params.gmm,
            &search,
        )?;
        let seconds = t.elapsed().as_secs_f64();
        let refitted = MotionModel {
            gmm: selection.gmm,
            gmm_scores: selection.scores,
            ..held.clone()
        };
        report(
            &format!(" ({starts} k-means start(s))"),
            &refitted,
            Some(seconds),
        );
    }
    Ok(())
}

/// `--kmeans-starts`: every count at least 1 (a clear error before any work otherwise).
pub(super) fn check_kmeans_starts(starts: &[usize]) -> CliResult {
    if starts.contains(&0) {
        return Err(anyhow::Error::msg(
            "--kmeans-starts 0: expected counts of k-means++ clusterings of at least 1, e.g. 10,1",
        ));
    }
    Ok(())
}

/// Constrained synthesis: the right hand's end position of each training clip as a target.
pub fn bench_synthesis(
    db: &Path,
    primitive: &str,
    joint: &str,
    dims: usize,
    count: usize,
) -> CliResult {
    let (db, _) = prepare(db, &CacheArgs::default())?;
    let p = db.primitive(primitive)?;
    let model = MotionModel::build(
        p,
        &db.name,
        &ModelParams::new(Method::Sfpca, dims),
        &NoProgress,
    )?;
    let j = model
        .skeleton
        .joint_index(joint)
        .ok_or_else(|| anyhow::anyhow!("no joint `{joint}`"))?;
    let set = FunctionalSet::from_primitive(p, None);
    let last = set.frames() - 1;
    let cm = model.skeleton.units.cm_per_unit().unwrap_or(1.0);
    let mut times = Vec::new();
    let mut errors = Vec::new();
    for i in 0..count.min(set.len()) {
        let pos = set.joint_positions(i, last);
        let c = Constraint {
            joint: j,
            frame: FrameRef::Last,
            position: pos[j],
            orientation: None,
        };
        let s = synthesize(&model, &[c], &SynthesisParams::default())?;
        times.push(s.seconds);
        errors.push(s.position_errors[0] * cm);
    }
    times.sort_by(f64::total_cmp);
    errors.sort_by(f64::total_cmp);
    let mean = times.iter().sum::<f64>() / times.len().max(1) as f64;
    println!(
        "constrained synthesis ({joint}@last, {} targets, {} latent dims): mean {:.3} s, median {:.3} s, max {:.3} s per clip; error median {:.3} cm, max {:.3} cm",
        times.len(),
        model.latent_dims(),
        mean,
        times[times.len() / 2],
        times[times.len() - 1],
        errors[errors.len() / 2],
        errors[errors.len() - 1]
    );
    Ok(())
}

/// t-SNE on `points` clustered points in `dims` dimensions.
pub fn bench_tsne(
    points: usize,
    dims: usize,
    perplexity: f64,
    iterations: usize,
    npy: Option<&Path>,
) -> CliResult {
    let (x, labels) = crate::analysis::clustered_points(points, dims, 11);
    if let Some(path) = npy {
        use npyz::WriterBuilder as _;
        let file =
            std::fs::File::create(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let mut w = npyz::WriteOptions::<f64>::new()
            .default_dtype()
            .shape(&[points as u64, dims as u64])
            .writer(std::io::BufWriter::new(file))
            .begin_nd()?;
        w.extend(x.iter().copied())?;
        w.finish()?;
    }
    let t = Instant::now();
    let e = crate::analysis::tsne(&x, points, dims, perplexity, iterations, 0)?;
    let s = t.elapsed().as_secs_f64();
    let flat: Vec<f64> = e.iter().flatten().copied().collect();
    let t = Instant::now();
    let agreement = crate::analysis::knn_agreement(&flat, points, 2, &labels, 5);
    let trust = crate::analysis::trustworthiness(&x, dims, &flat, 2, points, 5);
    let scores = t.elapsed().as_secs_f64();
    println!(
        "t-SNE of {points} points in {dims} dims (perplexity {perplexity}, {iterations} iterations, {} threads): {s:.3} s; k-NN agreement in 2-D {agreement:.3}, trustworthiness {trust:.3} (both scores: {scores:.3} s)",
        rayon::current_num_threads(),
    );
    Ok(())
}

/// EM cost on clustered points (10 Gaussian clusters): one E + M iteration at `components`,
/// one `Gmm::fit` run (k-means++ start and EM to convergence), and with `search` the BIC
/// search over `1..=components` exhaustive and screened ([`BicSearch`]).
pub fn bench_mixture(
    points: usize,
    dims: usize,
    components: usize,
    iterations: usize,
    search: bool,
) -> CliResult {
    use crate::stats::{Gmm, GmmParams};
    let (x, _) = crate::analysis::clustered_points(points, dims, 11);
    let one_run = GmmParams {
        runs: 1,
        ..GmmParams::new(components)
    };
    let t = Instant::now();
    let fitted = Gmm::fit(&x, dims, &one_run)?;
    let fit_s = t.elapsed().as_secs_f64();
    // Refining with a negative tolerance runs exactly `iterations` E + M steps.
    let fixed = GmmParams {
        max_iterations: iterations.max(1),
        tolerance: -1.0,
        ..one_run
    };
    let t = Instant::now();
    let refined = fitted.refine(&x, &fixed)?;
    let per_iteration = t.elapsed().as_secs_f64() / refined.iterations.max(1) as f64;
    println!(
        "mixture of {components} components on {points} points in {dims} dims ({} threads): {:.2} ms per E + M iteration; one run (k-means++ and EM, {} iterations) {fit_s:.2} s",
        rayon::current_num_threads(),
        1e3 * per_iteration,
        fitted.iterations,
    );
    // The starts of EM: run 0 clusters with 10 k-means++ starts, later runs with one.
    let n = x.len() / dims;
    let mut kmeans = crate::cluster::KMeansParams::new(components, 0);
    let t = Instant::now();
    crate::cluster::kmeans_labels(&x, n, dims, &kmeans)?;
    let ten = t.elapsed().as_secs_f64();
    kmeans.runs = 1;
    let t = Instant::now();
    crate::cluster::kmeans_labels(&x, n, dims, &kmeans)?;
    println!(
        "k-means++ with {components} clusters: {:.1} ms with 10 starts, {:.1} ms with one",
        1e3 * ten,
        1e3 * t.elapsed().as_secs_f64(),
    );
    if !search {
        return Ok(());
    }
    let params = GmmParams::new(1);
    let searches = [
        ("every run", BicSearch::exhaustive()),
        (
            "screened (2 runs, top 3 and neighbours)",
            BicSearch::default(),
        ),
    ];
    for (label, bic_search) in searches {
        let t = Instant::now();
        let s = select_by_bic_with(&x, dims, 1..=components, &params, &bic_search)?;
        println!(
            "BIC search over 1..={components} ({} runs each), {label}: {:.2} s, {} components, mean log-likelihood {:.4}",
            params.runs,
            t.elapsed().as_secs_f64(),
            s.gmm.components(),
            s.gmm.mean_log_likelihood(&x),
        );
    }
    Ok(())
}
