//! The order in which several primitives' models are built in parallel: the largest expected
//! work first, each thread taking the next one as it finishes (list scheduling). Each model
//! is built as it would be alone, so the order changes only the wall time.
//!
//! With `par_iter` over the primitives in database order, rayon splits the list in halves:
//! on the paper-scale database the SFPCA build's longest primitive (sidestep_left, ~175 s)
//! came last in the first half and ran alone for its last 85 s.

use std::sync::Mutex;

use crate::database::Primitive;
use crate::reduce::{Method, WEIGHT_FIT_CLIPS};

/// A rough estimate of a model build's seconds on one core, for ordering only: the mixture
/// search (about 3 ms per clip at 20 dims) and, for SFPCA, the weight fit (about 1.3 ms per
/// frame of its clips, at most [`WEIGHT_FIT_CLIPS`] of them). Both rates are from the
/// paper-scale database on the 2-core development machine.
pub fn expected_build_seconds(primitive: &Primitive, method: Method) -> f64 {
    let clips = primitive.num_clips() as f64;
    let mixture = 3e-3 * clips;
    match method {
        Method::Sfpca => {
            let fit_frames = primitive.num_clips().min(WEIGHT_FIT_CLIPS) * primitive.frames;
            mixture + 1.3e-3 * fit_frames as f64
        }
        _ => mixture,
    }
}

/// `f(i, &items[i])` for every item, on rayon's threads, started in decreasing order of
/// `cost` (ties in input order); the results in input order.
///
/// ```
/// use motion_atlas::stats::map_largest_first;
/// let squares = map_largest_first(&[3, 1, 2], |&x| x as f64, |_, &x| x * x);
/// assert_eq!(squares, vec![9, 1, 4]);
/// ```
pub fn map_largest_first<T: Sync, R: Send>(
    items: &[T],
    cost: impl Fn(&T) -> f64,
    f: impl Fn(usize, &T) -> R + Sync,
) -> Vec<R> {
    let mut order: Vec<usize> = (0..items.len()).collect();
    let costs: Vec<f64> = items.iter().map(cost).collect();
    order.sort_by(|&a, &b| costs[b].total_cmp(&costs[a]).then(a.cmp(&b)));
    let results: Vec<Mutex<Option<R>>> = items.iter().map(|_| Mutex::new(None)).collect();
    // FIFO: every thread, the spawning one included, takes the jobs in the order spawned.
    rayon::scope_fifo(|scope| {
        for &i in &order {
            let (f, results) = (&f, &results);
            scope.spawn_fifo(move |_| {
                let result = f(i, &items[i]);
                *results[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(result);
            });
        }
    });
    results
        .into_iter()
        .map(|r| {
            r.into_inner()
                .unwrap_or_else(|e| e.into_inner())
                .expect("every job ran")
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With one thread the jobs run exactly in decreasing cost, ties in input order; the
    /// results come back in input order.
    #[test]
    fn one_thread_runs_the_largest_first() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let started = std::sync::Mutex::new(Vec::new());
        let costs = [2.0, 5.0, 1.0, 5.0, 3.0];
        let out = pool.install(|| {
            map_largest_first(
                &costs,
                |&c| c,
                |i, &c| {
                    started.lock().unwrap().push(i);
                    c * 10.0
                },
            )
        });
        assert_eq!(out, vec![20.0, 50.0, 10.0, 50.0, 30.0]);
        assert_eq!(started.into_inner().unwrap(), vec![1, 3, 4, 0, 2]);
    }

    /// On the paper-scale shapes the SFPCA estimate puts the long sidesteps first and the
    /// walk steps, whose weight fits are short, after the arm raises.
    #[test]
    fn the_estimate_ranks_long_clips_above_many_short_ones() {
        let dir = tempfile::tempdir().unwrap();
        let toml = crate::demo::write_demo_database(dir.path()).unwrap();
        let config = crate::database::DatabaseConfig::from_path(&toml).unwrap();
        let db = crate::database::build_database(&config, &crate::database::NoProgress).unwrap();
        let p = &db.primitives[0];
        let shaped = |clips: usize, frames: usize| Primitive {
            clips: vec![p.clips[0].clone(); clips],
            frames,
            ..p.clone()
        };
        let sidestep = shaped(770, 203);
        let raise = shaped(1540, 55);
        let walk = shaped(10489, 15);
        let sfpca = |q: &Primitive| expected_build_seconds(q, Method::Sfpca);
        let fpca = |q: &Primitive| expected_build_seconds(q, Method::Fpca);
        assert!(sfpca(&sidestep) > sfpca(&raise) && sfpca(&raise) > sfpca(&walk));
        assert!(fpca(&walk) > fpca(&raise) && fpca(&raise) > fpca(&sidestep));
    }
}
