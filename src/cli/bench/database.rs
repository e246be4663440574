//! `bench parse` and `bench build-db`: BVH parse throughput (and FK per frame) and the cold
//! build of a database.

use std::path::PathBuf;
use std::time::Instant;

use crate::bvh::Bvh;
use crate::cli::CliResult;
use crate::motion::{Pose, Take};

pub(super) fn bench_parse(dir: &std::path::Path, repeat: usize) -> CliResult {
    let files = crate::fsio::find_bvh_files(dir);
    if files.is_empty() {
        return Err(anyhow::anyhow!("no .bvh files under {}", dir.display()));
    }
    let mut loaded: Vec<(PathBuf, Vec<u8>)> = files
        .iter()
        .map(|p| std::fs::read(p).map(|b| (p.clone(), b)))
        .collect::<Result<_, _>>()?;
    loaded.sort_by_key(|(_, b)| std::cmp::Reverse(b.len()));
    let total_bytes: usize = loaded.iter().map(|(_, b)| b.len()).sum();

    // 1. Throughput on the 5 largest files, one thread, best of `repeat`.
    println!("parse throughput (one core, best of {repeat}):");
    for (path, bytes) in loaded.iter().take(5) {
        let mut best = f64::INFINITY;
        for _ in 0..repeat.max(1) {
            let t = Instant::now();
            let bvh = Bvh::parse(bytes).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            std::hint::black_box(&bvh);
            best = best.min(t.elapsed().as_secs_f64());
        }
        println!(
            "  {:>8.1} MB/s  {:>7.2} ms  {:>6.2} MB  {}",
            bytes.len() as f64 / 1e6 / best,
            best * 1e3,
            bytes.len() as f64 / 1e6,
            path.display()
        );
    }

    // 2. Parse + quaternions + FK of every frame of every file, one thread, from memory.
    let t = Instant::now();
    let mut joint_frames = 0usize;
    let mut checksum = 0.0;
    for (path, bytes) in &loaded {
        let bvh = Bvh::parse(bytes).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let take = Take::from_bvh(&bvh).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let mut pose = Pose::new(&take.skeleton);
        for f in 0..take.num_frames() {
            pose.compute(&take, f);
            checksum += pose.positions[pose.positions.len() - 1].x;
            joint_frames += pose.positions.len();
        }
    }
    let dt = t.elapsed().as_secs_f64();
    std::hint::black_box(checksum);
    println!(
        "parse + FK of all {} files ({:.1} MB, {} joint-frames): {:.3} s ({:.1} MB/s, {:.1} M joint positions/s)",
        loaded.len(),
        total_bytes as f64 / 1e6,
        joint_frames,
        dt,
        total_bytes as f64 / 1e6 / dt,
        joint_frames as f64 / 1e6 / dt
    );
    Ok(())
}

pub(super) fn bench_build_db(db: &std::path::Path, repeat: usize) -> CliResult {
    let config = crate::database::DatabaseConfig::from_path(db)?;
    let mut times = Vec::new();
    let mut summary = String::new();
    for _ in 0..repeat.max(1) {
        let t = Instant::now();
        let prepared = crate::database::build_database(&config, &crate::database::NoProgress)?;
        times.push(t.elapsed().as_secs_f64());
        summary = prepared
            .primitives
            .iter()
            .map(|p| {
                format!(
                    "{} ({} clips, T={}, K={})",
                    p.name,
                    p.num_clips(),
                    p.frames,
                    p.basis_size
                )
            })
            .collect::<Vec<_>>()
            .join(", ");
    }
    let best = times.iter().copied().fold(f64::INFINITY, f64::min);
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    println!(
        "cold build of {} ({} threads): best {:.3} s, mean {:.3} s over {} runs: {summary}",
        db.display(),
        rayon::current_num_threads(),
        best,
        mean,
        times.len()
    );
    Ok(())
}
