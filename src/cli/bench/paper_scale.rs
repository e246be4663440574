//! `motion-atlas bench paper-scale`: the paper's database size (§6.1: 10 actions, 1.92 M
//! frames) on this machine. Ten primitives are cut from the shared Bandai Namco captures
//! (straight and turning walk steps of both stance sides, sidesteps both ways, runs, and
//! three arm-raising actions); every capture is replicated with small random perturbations
//! of its rotation channels until the total reaches the requested frames (written once
//! into `--out`, reused while the request is the same). Then the whole build runs in this
//! process — `build-db`, and FPCA, normalized FPCA and SFPCA models with their mixtures at
//! 20 dims for every primitive — printing per stage its seconds, clips and peak memory, and
//! a log–log table of cost against clips on the largest primitive.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;

use crate::bvh::Bvh;
use crate::cli::CliResult;
use crate::cli::sfpca_start::SfpcaStartArgs;
use crate::database::{DatabaseConfig, NoProgress, PreparedDatabase, build_database};
use crate::reduce::{FunctionalSet, Method, sfpca_objective};
use crate::stats::{ModelParams, MotionModel};

/// The ten primitives: name, file patterns (relative to the mocap folder), and the cutting
/// rule's TOML lines.
const PRIMITIVES: [(&str, &str, &str); 10] = [
    (
        "walk_leftStance",
        "dataset-2_walk_",
        "rule = \"steps\"\nside = \"left\"",
    ),
    (
        "walk_rightStance",
        "dataset-2_walk_",
        "rule = \"steps\"\nside = \"right\"",
    ),
    (
        "turn_leftStance",
        "dataset-2_walk-turn-",
        "rule = \"steps\"\nside = \"left\"",
    ),
    (
        "turn_rightStance",
        "dataset-2_walk-turn-",
        "rule = \"steps\"\nside = \"right\"",
    ),
    ("sidestep_left", "dataset-1_walk-left_", "rule = \"whole\""),
    (
        "sidestep_right",
        "dataset-1_walk-right_",
        "rule = \"whole\"",
    ),
    ("run", "dataset-2_run_", "rule = \"whole\""),
    (
        "raise_rightHand",
        "dataset-2_raise-up-right-hand_",
        "rule = \"whole\"",
    ),
    (
        "raise_leftHand",
        "dataset-2_raise-up-left-hand_",
        "rule = \"whole\"",
    ),
    (
        "raise_bothHands",
        "dataset-2_raise-up-both-hands_",
        "rule = \"whole\"",
    ),
];

/// Written beside the generated data: what was generated (a different request regenerates).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct Manifest {
    version: u32,
    requested_frames: usize,
    copies: usize,
    files: usize,
    frames: usize,
}

const MANIFEST_VERSION: u32 = 1;
const DIMS: usize = 20;

/// Peak resident memory since the last [`reset_peak`], in MB (Linux; 0 elsewhere).
fn peak_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// Resets the peak resident memory to the current one (Linux ≥ 4.0: `clear_refs` 5).
fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// The source captures of the ten primitives (each file once), sorted.
fn sources(mocap: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for dataset in ["dataset-1", "dataset-2"] {
        let dir = mocap.join("bandai-namco").join(dataset).join("data");
        let entries =
            std::fs::read_dir(&dir).map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.ends_with(".bvh") && PRIMITIVES.iter().any(|(_, p, _)| name.starts_with(p)) {
                files.push(e.path());
            }
        }
    }
    files.sort();
    if files.is_empty() {
        return Err(anyhow::anyhow!(
            "no Bandai Namco captures under {}",
            mocap.join("bandai-namco").display()
        ));
    }
    Ok(files)
}

/// Copy `k` of a capture: every rotation channel gets a constant offset (sd 1°) and a slow
/// sine (up to 1°, 0.2–0.8 Hz), seeded by the file and the copy; copy 0 is the capture.
fn perturbed(bvh: &Bvh, file: usize, k: usize) -> Bvh {
    use rand::{Rng as _, SeedableRng as _};
    let mut out = bvh.clone();
    if k == 0 {
        return out;
    }
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(((file as u64) << 32) ^ k as u64);
    let rotation: Vec<usize> = bvh
        .nodes
        .iter()
        .flat_map(|n| {
            n.channels
                .iter()
                .enumerate()
                .filter(|(_, c)| c.is_rotation())
                .map(move |(i, _)| n.first_channel + i)
        })
        .collect();
    let waves: Vec<(f64, f64, f64, f64)> = rotation
        .iter()
        .map(|_| {
            (
                rng.sample::<f64, _>(rand_distr::StandardNormal),
                rng.gen_range(0.0..1.0),
                rng.gen_range(0.2..0.8),
                rng.gen_range(0.0..std::f64::consts::TAU),
            )
        })
        .collect();
    let nc = bvh.num_channels;
    for f in 0..bvh.frames {
        let t = f as f64 * bvh.frame_time;
        for (&c, &(offset, amplitude, hz, phase)) in rotation.iter().zip(&waves) {
            out.values[f * nc + c] +=
                offset + amplitude * (std::f64::consts::TAU * hz * t + phase).sin();
        }
    }
    out
}

/// Generates (or reuses) the database under `out`; returns its description's path.
fn generate(mocap: &Path, out: &Path, frames: usize) -> anyhow::Result<(PathBuf, Manifest, bool)> {
    let toml = out.join("paper-scale.toml");
    let manifest_path = out.join("manifest.json");
    let files = sources(mocap)?;
    let parsed: Vec<Bvh> = files
        .par_iter()
        .map(|f| Bvh::from_path(f).map_err(|e| anyhow::anyhow!("{}: {e}", f.display())))
        .collect::<Result<_, _>>()?;
    let source_frames: usize = parsed.iter().map(|b| b.frames).sum();
    let copies = frames.div_ceil(source_frames.max(1)).max(1);
    let manifest = Manifest {
        version: MANIFEST_VERSION,
        requested_frames: frames,
        copies,
        files: files.len() * copies,
        frames: source_frames * copies,
    };
    let existing: Option<Manifest> = std::fs::read_to_string(&manifest_path)
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok());
    if existing.as_ref() == Some(&manifest) && toml.is_file() {
        return Ok((toml, manifest, true));
    }
    let data = out.join(format!("data-{copies}"));
    std::fs::create_dir_all(&data).map_err(|e| anyhow::anyhow!("{}: {e}", data.display()))?;
    let jobs: Vec<(usize, usize)> = (0..files.len())
        .flat_map(|f| (0..copies).map(move |k| (f, k)))
        .collect();
    jobs.par_iter().try_for_each(|&(f, k)| {
        let stem = files[f].file_stem().unwrap_or_default().to_string_lossy();
        let path = data.join(format!("{stem}_c{k:04}.bvh"));
        let bytes = perturbed(&parsed[f], f, k).to_bvh_string();
        crate::fsio::write_atomic(&path, bytes.as_bytes())
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
    })?;
    let mut text = String::from(
        "# Generated by `motion-atlas bench paper-scale`: the Bandai Namco captures of\n\
         # ../shared/mocap, each replicated with small random perturbations of its rotation\n\
         # channels. Licence of the captures: CC BY-NC 4.0.\nname = \"paper-scale\"\n",
    );
    for (name, prefix, rule) in PRIMITIVES {
        text.push_str(&format!(
            "\n[[primitive]]\nname = \"{name}\"\nfiles = [\"data-{copies}/{prefix}*.bvh\"]\n{rule}\n"
        ));
    }
    crate::fsio::write_atomic(&toml, text.as_bytes())
        .map_err(|e| anyhow::anyhow!("{}: {e}", toml.display()))?;
    let json = serde_json::to_string_pretty(&manifest)?;
    crate::fsio::write_atomic(&manifest_path, json.as_bytes())
        .map_err(|e| anyhow::anyhow!("{}: {e}", manifest_path.display()))?;
    Ok((toml, manifest, false))
}

/// One row of the per-stage table.
struct Stage {
    name: String,
    seconds: f64,
    clips: usize,
    peak_mb: f64,
}

fn print_stages(stages: &[Stage]) {
    println!(
        "{:<28} {:>10} {:>9} {:>10}",
        "stage", "seconds", "clips", "peak MB"
    );
    for s in stages {
        println!(
            "{:<28} {:>10.1} {:>9} {:>10.0}",
            s.name, s.seconds, s.clips, s.peak_mb
        );
    }
}

/// Notes when a model build reaches its mixture stage.
struct MixtureClock(std::sync::Mutex<Option<Instant>>);

impl crate::progress::Progress for MixtureClock {
    fn report(&self, stage: &str, _done: usize, _total: usize) {
        if stage == "mixture"
            && let Ok(mut started) = self.0.lock()
        {
            started.get_or_insert_with(Instant::now);
        }
    }
}

/// Builds one method's models for every primitive, the primitives in parallel and the largest
/// expected first as `build` does ([`crate::stats::build_models`]): each primitive's line
/// gives its own wall time, which overlaps the others'.
fn build_models(
    db: &PreparedDatabase,
    method: Method,
    sfpca_start: &SfpcaStartArgs,
) -> anyhow::Result<Stage> {
    let mut params = ModelParams::new(method, DIMS);
    params.reduction.method = params.reduction.method.with_sfpca(|s| sfpca_start.apply(s));
    reset_peak();
    let t = Instant::now();
    let built: Vec<anyhow::Result<String>> = crate::stats::map_largest_first(
        &db.primitives,
        |p| crate::stats::expected_build_seconds(p, method),
        |_, p| {
            let dims = DIMS.min(p.num_clips().saturating_sub(1)).max(1);
            let started = Instant::now();
            let mixture_started = MixtureClock(std::sync::Mutex::new(None));
            let params = ModelParams {
                reduction: params.reduction.with_dims(dims),
                ..params.clone()
            };
            let model = MotionModel::build(p, &db.name, &params, &mixture_started)
                .map_err(|e| anyhow::anyhow!("{} {}: {e}", method.name(), p.name))?;
            let seconds = started.elapsed().as_secs_f64();
            let mixture = mixture_started
                .0
                .into_inner()
                .ok()
                .flatten()
                .map_or(0.0, |t| t.elapsed().as_secs_f64());
            Ok(format!(
                "  {} {}: {} clips, {dims} dims, {} mixture components, {seconds:.1} s \
                 (reduction {:.1} s, mixture {mixture:.1} s)",
                method.name(),
                p.name,
                p.num_clips(),
                model.gmm.components(),
                seconds - mixture,
            ))
        },
    );
    for line in built {
        println!("{}", line?);
    }
    Ok(Stage {
        name: format!("build {} (10 primitives)", method.name()),
        seconds: t.elapsed().as_secs_f64(),
        clips: db.primitives.iter().map(|p| p.num_clips()).sum(),
        peak_mb: peak_mb(),
    })
}

/// Cost against clips on one primitive: `build-db` of the first source files giving at
/// least N clips, and one SFPCA objective + gradient evaluation on N clips.
fn growth(db: &PreparedDatabase, out: &Path) -> anyhow::Result<()> {
    let Some(p) = db.primitives.iter().max_by_key(|p| p.num_clips()) else {
        return Ok(());
    };
    let (_, _, rule) = PRIMITIVES
        .iter()
        .find(|(n, _, _)| *n == p.name)
        .ok_or_else(|| anyhow::Error::msg("unknown primitive"))?;
    // Clips per source file, in file order.
    let mut per_file: Vec<(String, usize)> = Vec::new();
    for c in &p.clips {
        match per_file.iter_mut().find(|(s, _)| *s == c.source) {
            Some(e) => e.1 += 1,
            None => per_file.push((c.source.clone(), 1)),
        }
    }
    per_file.sort();
    println!(
        "\ncost against clips on {} ({} clips in all), log–log slope between rows (1 = linear):",
        p.name,
        p.num_clips()
    );
    println!(
        "{:>7} {:>16} {:>8} {:>22} {:>8}",
        "clips", "build-db s", "slope", "SFPCA obj+grad ms", "slope"
    );
    let set = FunctionalSet::from_primitive(p, None);
    let mut previous: Option<(usize, usize, f64, f64)> = None;
    for n in [250usize, 1000, 4000] {
        if n > p.num_clips() {
            println!("{n:>7} (not enough clips; ask for more --frames)");
            continue;
        }
        // build-db on the first files that give ≥ n clips.
        let mut files = Vec::new();
        let mut got = 0;
        for (source, count) in &per_file {
            if got >= n {
                break;
            }
            files.push(source.clone());
            got += count;
        }
        // The sources as absolute paths: the TOML's own folder is where relative ones resolve.
        let list = files
            .iter()
            .map(|f| std::path::absolute(f).map(|f| format!("{f:?}")))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| anyhow::anyhow!("{}: {e}", out.display()))?
            .join(", ");
        let toml = out.join(format!("growth-{n}.toml"));
        let text = format!(
            "name = \"growth-{n}\"\n\n[[primitive]]\nname = \"{}\"\nfiles = [{list}]\n{rule}\n",
            p.name
        );
        crate::fsio::write_atomic(&toml, text.as_bytes())
            .map_err(|e| anyhow::anyhow!("{}: {e}", toml.display()))?;
        let config = DatabaseConfig::from_path(&toml)?;
        let t = Instant::now();
        let built = build_database(&config, &NoProgress)?;
        let build_s = t.elapsed().as_secs_f64();
        let built_clips = built.primitives[0].num_clips();
        // One SFPCA evaluation on n distinct clips.
        let indices: Vec<usize> = (0..n).collect();
        let subset = set.subset(&indices);
        let objective = sfpca_objective(&subset, DIMS);
        let w = vec![1.0; subset.dims];
        let mut eval = f64::INFINITY;
        for _ in 0..3 {
            let t = Instant::now();
            objective.evaluate(&w, true)?;
            eval = eval.min(t.elapsed().as_secs_f64());
        }
        let slope = |a: f64, b: f64, na: usize, nb: usize| {
            format!("{:.2}", (b / a).ln() / (nb as f64 / na as f64).ln())
        };
        let (s1, s2) = match previous {
            Some((pn_built, pn, pb, pe)) => (
                slope(pb, build_s, pn_built, built_clips),
                slope(pe, eval, pn, n),
            ),
            None => ("-".into(), "-".into()),
        };
        println!(
            "{n:>7} {:>10.2} ({built_clips:>5}) {s1:>8} {:>22.2} {s2:>8}",
            build_s,
            eval * 1e3
        );
        previous = Some((built_clips, n, build_s, eval));
    }
    Ok(())
}

pub fn bench_paper_scale(
    frames: usize,
    out: &Path,
    mocap: &Path,
    sfpca_start: &SfpcaStartArgs,
) -> CliResult {
    let mut stages = Vec::new();
    reset_peak();
    let t = Instant::now();
    let (toml, manifest, reused) = generate(mocap, out, frames)?;
    stages.push(Stage {
        name: if reused {
            "generate (reused)".into()
        } else {
            "generate".into()
        },
        seconds: t.elapsed().as_secs_f64(),
        clips: 0,
        peak_mb: peak_mb(),
    });
    println!(
        "paper-scale database in {}: {} files ({} copies of each capture), {} frames ({} threads)",
        out.display(),
        manifest.files,
        manifest.copies,
        manifest.frames,
        rayon::current_num_threads()
    );
    println!("SFPCA weight fits: {}", sfpca_start.label());
    let config = DatabaseConfig::from_path(&toml)?;
    reset_peak();
    let t = Instant::now();
    let db = build_database(&config, &NoProgress)?;
    let clips: usize = db.primitives.iter().map(|p| p.num_clips()).sum();
    stages.push(Stage {
        name: "build-db".into(),
        seconds: t.elapsed().as_secs_f64(),
        clips,
        peak_mb: peak_mb(),
    });
    for p in &db.primitives {
        println!(
            "  build-db {}: {} clips, T = {}, K = {}, {:.1} s",
            p.name,
            p.num_clips(),
            p.frames,
            p.basis_size,
            p.build_seconds
        );
    }
    for method in [Method::Fpca, Method::Nfpca, Method::Sfpca] {
        stages.push(build_models(&db, method, sfpca_start)?);
    }
    let total: f64 = stages[1..].iter().map(|s| s.seconds).sum();
    let peak = stages[1..].iter().map(|s| s.peak_mb).fold(0.0, f64::max);
    println!();
    print_stages(&stages);
    println!(
        "whole build (build-db + three methods with mixtures, 10 primitives): {total:.1} s, peak {peak:.0} MB"
    );
    growth(&db, out)?;
    Ok(())
}
