//! Latent-space analysis: structure scores on synthetic data with known answers, t-SNE, and
//! the `latent` command on real data.

mod common;

use std::path::PathBuf;

use motion_atlas::analysis::{knn_agreement, trustworthiness, tsne};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

/// `per` points around each of `k` random centres in `d` dims (centres ~ N(0, 10²)).
fn clustered(k: usize, per: usize, d: usize, seed: u64) -> (Vec<f64>, Vec<usize>) {
    let mut r = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let centres: Vec<Vec<f64>> = (0..k)
        .map(|_| {
            (0..d)
                .map(|_| 10.0 * r.sample::<f64, _>(StandardNormal))
                .collect()
        })
        .collect();
    let mut x = Vec::new();
    let mut labels = Vec::new();
    for (c, centre) in centres.iter().enumerate() {
        for _ in 0..per {
            x.extend(
                centre
                    .iter()
                    .map(|m| m + r.sample::<f64, _>(StandardNormal)),
            );
            labels.push(c);
        }
    }
    (x, labels)
}

#[test]
fn knn_agreement_is_near_one_on_clusters_and_near_chance_when_shuffled() {
    let (x, labels) = clustered(4, 50, 10, 1);
    let n = labels.len();
    let a = knn_agreement(&x, n, 10, &labels, 5);
    assert!(a > 0.98, "agreement {a}");
    let mut shuffled = labels.clone();
    shuffled.shuffle(&mut rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(2));
    let s = knn_agreement(&x, n, 10, &shuffled, 5);
    // Chance for 4 equal groups: (50 − 1) / (200 − 1) ≈ 0.246.
    assert!((s - 0.246).abs() < 0.06, "shuffled agreement {s}");
}

#[test]
fn trustworthiness_is_one_for_an_isometry_and_lower_for_noise() {
    let (x, _) = clustered(3, 30, 2, 3);
    let n = x.len() / 2;
    // A rotation keeps every neighbourhood.
    let rotated: Vec<f64> = x
        .chunks(2)
        .flat_map(|p| [0.6 * p[0] - 0.8 * p[1], 0.8 * p[0] + 0.6 * p[1]])
        .collect();
    let t = trustworthiness(&x, 2, &rotated, 2, n, 5);
    assert!((t - 1.0).abs() < 1e-12, "{t}");
    let mut r = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(4);
    let noise: Vec<f64> = (0..2 * n).map(|_| r.sample(StandardNormal)).collect();
    let t = trustworthiness(&x, 2, &noise, 2, n, 5);
    assert!(t < 0.7, "random embedding trustworthiness {t}");
}

#[test]
fn tsne_keeps_clusters_apart() {
    let (x, labels) = clustered(3, 40, 20, 5);
    let n = labels.len();
    let e = tsne(&x, n, 20, 20.0, 500, 0).unwrap();
    let flat: Vec<f64> = e.iter().flatten().copied().collect();
    assert!(flat.iter().all(|v| v.is_finite()));
    assert!(knn_agreement(&flat, n, 2, &labels, 5) > 0.95);
    assert!(trustworthiness(&x, 20, &flat, 2, n, 5) > 0.9);
    // Seeded: the same seed gives the same map, whatever the number of threads.
    assert_eq!(e, tsne(&x, n, 20, 20.0, 500, 0).unwrap());
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    assert_eq!(
        e,
        one_thread.install(|| tsne(&x, n, 20, 20.0, 500, 0).unwrap())
    );
    assert_ne!(e, tsne(&x, n, 20, 20.0, 500, 1).unwrap());
    assert!(tsne(&x[..3 * 20], 3, 20, 5.0, 100, 0).is_err());
}

#[test]
fn latent_command_writes_points_scores_and_plot() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (csv, png) = (dir.path().join("latent.csv"), dir.path().join("latent.png"));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .arg("latent")
        .arg(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/bandai-reach.toml"))
        .args([
            "--primitive",
            "reach_rightHand",
            "--dims",
            "8",
            "--clusters",
            "3",
        ])
        .arg("--csv")
        .arg(&csv)
        .arg("--plot")
        .arg(&png)
        .arg("--no-cache")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("clip,method,label,x,y"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 24 * 3);
    let labels: std::collections::BTreeSet<&str> = rows.iter().map(|r| r[2]).collect();
    assert_eq!(labels.len(), 3);
    let scores = std::fs::read_to_string(dir.path().join("latent_scores.csv")).unwrap();
    let mut lines = scores.lines();
    assert_eq!(
        lines.next(),
        Some("method,dims,knn_agreement,trustworthiness,seconds")
    );
    for l in lines {
        let v: Vec<&str> = l.split(',').collect();
        let (a, t): (f64, f64) = (v[2].parse().unwrap(), v[3].parse().unwrap());
        assert!((0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&t), "{l}");
    }
    let image = image::open(&png).unwrap();
    assert_eq!(image.width(), 3 * 520);
}
