//! `motion-atlas bench retarget`: retargeting and glTF writing times.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::cli::CliResult;
use crate::export::{GlbOptions, bvh_bytes, glb_bytes};
use crate::motion::retarget::{RetargetParams, retarget};

/// Best and mean of `repeat` runs of `f`, in milliseconds.
fn time(repeat: usize, mut f: impl FnMut()) -> (f64, f64) {
    let mut all = Vec::with_capacity(repeat);
    for _ in 0..repeat.max(1) {
        let t = Instant::now();
        f();
        all.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let best = all.iter().copied().fold(f64::INFINITY, f64::min);
    (best, all.iter().sum::<f64>() / all.len() as f64)
}

pub fn bench_retarget(take: &Path, characters: &[PathBuf], repeat: usize) -> CliResult {
    let source = crate::cli::export::read_take(take)?;
    let n = source.num_frames();
    println!(
        "{}: {n} frames, {} joints; {repeat} runs each (best / mean)",
        take.display(),
        source.skeleton.num_joints()
    );
    for path in characters {
        let character = crate::cli::export::read_character(path, &Default::default())?;
        let params = RetargetParams::default();
        let unpinned = RetargetParams {
            foot_lock: false,
            ..RetargetParams::default()
        };
        let out = retarget(&source, &character, &params)?;
        let (best, mean) = time(repeat, || {
            let _ = retarget(&source, &character, &params);
        });
        let (best_free, mean_free) = time(repeat, || {
            let _ = retarget(&source, &character, &unpinned);
        });
        let (bvh_best, _) = time(repeat, || {
            let _ = bvh_bytes(&out.take);
        });
        let mut size = 0;
        let (glb_best, _) = time(repeat, || {
            size = glb_bytes(&out.take, &GlbOptions::default()).map_or(0, |b| b.len());
        });
        println!(
            "{} ({} joints): retarget {best:.2} / {mean:.2} ms ({:.1} µs per frame); without the \
             foot pins {best_free:.2} / {mean_free:.2} ms; write BVH {bvh_best:.2} ms, .glb \
             {glb_best:.2} ms ({size} bytes)",
            path.file_name().unwrap_or_default().to_string_lossy(),
            character.skeleton.num_joints(),
            best * 1e3 / n as f64,
        );
    }
    Ok(())
}
