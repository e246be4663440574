//! Barnes–Hut t-SNE in 2-D (van der Maaten 2014), written here so that it is deterministic for
//! a seed and parallel (rayon): exact k-nearest neighbours (k = 3 · perplexity), per-point
//! perplexity calibration, symmetric sparse P, early exaggeration 12 for 250 iterations,
//! momentum 0.5 → 0.8, gains, learning rate 200, and a quadtree for the repulsive forces
//! (θ = 0.5).

use rand::SeedableRng as _;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

const THETA: f64 = 0.5;
const EXAGGERATION: f64 = 12.0;
const EXAGGERATION_ITERATIONS: usize = 250;
const LEARNING_RATE: f64 = 200.0;

/// Sparse symmetric input similarities: for each point, (neighbour, p_ij).
fn input_similarities(x: &[f64], n: usize, d: usize, perplexity: f64) -> Vec<Vec<(usize, f64)>> {
    let k = ((3.0 * perplexity) as usize).clamp(1, n - 1);
    let conditional: Vec<Vec<(usize, f64)>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let xi = &x[i * d..(i + 1) * d];
            let mut dist: Vec<(f64, usize)> = (0..n)
                .filter(|&j| j != i)
                .map(|j| {
                    let s: f64 = xi
                        .iter()
                        .zip(&x[j * d..(j + 1) * d])
                        .map(|(a, b)| (a - b) * (a - b))
                        .sum();
                    (s, j)
                })
                .collect();
            dist.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            dist.truncate(k);
            dist.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            // Binary search of the precision β for the wanted entropy log(perplexity).
            let target = perplexity.ln();
            let (mut beta, mut lo, mut hi) = (1.0, f64::NEG_INFINITY, f64::INFINITY);
            let d0 = dist[0].0;
            let mut p = vec![0.0; k];
            for _ in 0..200 {
                let mut sum = 0.0;
                for (pj, (dj, _)) in p.iter_mut().zip(&dist) {
                    *pj = (-beta * (dj - d0)).exp();
                    sum += *pj;
                }
                let mut h = 0.0;
                for (pj, (dj, _)) in p.iter().zip(&dist) {
                    h += beta * (dj - d0) * pj;
                }
                let entropy = h / sum + sum.ln();
                p.iter_mut().for_each(|v| *v /= sum);
                let diff = entropy - target;
                if diff.abs() < 1e-5 {
                    break;
                }
                if diff > 0.0 {
                    lo = beta;
                    beta = if hi.is_finite() {
                        (beta + hi) / 2.0
                    } else {
                        beta * 2.0
                    };
                } else {
                    hi = beta;
                    beta = if lo.is_finite() {
                        (beta + lo) / 2.0
                    } else {
                        beta / 2.0
                    };
                }
            }
            dist.iter().zip(p).map(|((_, j), pj)| (*j, pj)).collect()
        })
        .collect();
    // Symmetrize: p_ij = (p_j|i + p_i|j) / 2n.
    let mut rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for (i, row) in conditional.iter().enumerate() {
        for &(j, p) in row {
            rows[i].push((j, p));
            rows[j].push((i, p));
        }
    }
    rows.par_iter_mut().for_each(|row| {
        row.sort_by_key(|e| e.0);
        let mut merged: Vec<(usize, f64)> = Vec::with_capacity(row.len());
        for &(j, p) in row.iter() {
            match merged.last_mut() {
                Some(last) if last.0 == j => last.1 += p,
                _ => merged.push((j, p)),
            }
        }
        merged.iter_mut().for_each(|e| e.1 /= 2.0 * n as f64);
        *row = merged;
    });
    rows
}

/// A quadtree node: a square cell with its points' centre of mass and count.
#[derive(Clone, Copy)]
struct Cell {
    centre: [f64; 2],
    half: f64,
    mass: [f64; 2],
    count: usize,
    /// Index of the first of 4 children, 0 if a leaf.
    children: usize,
    /// The point of a leaf holding exactly one.
    point: usize,
}

struct QuadTree {
    cells: Vec<Cell>,
}

impl QuadTree {
    fn build(y: &[[f64; 2]]) -> QuadTree {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in y {
            for c in 0..2 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        let half = ((hi[0] - lo[0]).max(hi[1] - lo[1]) / 2.0).max(1e-9) * 1.0001;
        let root = Cell {
            centre: [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0],
            half,
            mass: [0.0; 2],
            count: 0,
            children: 0,
            point: usize::MAX,
        };
        let mut tree = QuadTree { cells: vec![root] };
        for (i, p) in y.iter().enumerate() {
            tree.insert(0, i, *p, y, 0);
        }
        tree
    }

    fn insert(&mut self, cell: usize, i: usize, p: [f64; 2], y: &[[f64; 2]], depth: usize) {
        let c = &mut self.cells[cell];
        let n = c.count as f64;
        c.mass = [
            (c.mass[0] * n + p[0]) / (n + 1.0),
            (c.mass[1] * n + p[1]) / (n + 1.0),
        ];
        c.count += 1;
        if c.count == 1 {
            c.point = i;
            return;
        }
        if depth > 40 {
            // Coincident points: keep them aggregated in this leaf.
            return;
        }
        if c.children == 0 {
            let (centre, half) = (c.centre, c.half / 2.0);
            let first = self.cells.len();
            self.cells[cell].children = first;
            for q in 0..4 {
                let dx = if q & 1 == 0 { -half } else { half };
                let dy = if q & 2 == 0 { -half } else { half };
                self.cells.push(Cell {
                    centre: [centre[0] + dx, centre[1] + dy],
                    half,
                    mass: [0.0; 2],
                    count: 0,
                    children: 0,
                    point: usize::MAX,
                });
            }
            let old = self.cells[cell].point;
            self.cells[cell].point = usize::MAX;
            if old != usize::MAX {
                let q = self.quadrant(cell, y[old]);
                self.insert(first + q, old, y[old], y, depth + 1);
            }
        }
        let q = self.quadrant(cell, p);
        let first = self.cells[cell].children;
        self.insert(first + q, i, p, y, depth + 1);
    }

    fn quadrant(&self, cell: usize, p: [f64; 2]) -> usize {
        let c = self.cells[cell].centre;
        usize::from(p[0] >= c[0]) | (usize::from(p[1] >= c[1]) << 1)
    }

    /// Repulsive force on point `i` (unnormalized) and its share of Z.
    fn repulsion(&self, i: usize, p: [f64; 2], stack: &mut Vec<usize>) -> ([f64; 2], f64) {
        let mut force = [0.0; 2];
        let mut z = 0.0;
        stack.clear();
        stack.push(0);
        while let Some(c) = stack.pop() {
            let cell = &self.cells[c];
            if cell.count == 0 || (cell.count == 1 && cell.point == i) {
                continue;
            }
            let dx = p[0] - cell.mass[0];
            let dy = p[1] - cell.mass[1];
            let d2 = dx * dx + dy * dy;
            if cell.children == 0 || (2.0 * cell.half) * (2.0 * cell.half) < THETA * THETA * d2 {
                // A leaf of coincident points may contain i itself.
                let count = if cell.children == 0 && cell.count > 1 && d2 == 0.0 {
                    cell.count as f64 - 1.0
                } else {
                    cell.count as f64
                };
                let q = 1.0 / (1.0 + d2);
                z += count * q;
                force[0] += count * q * q * dx;
                force[1] += count * q * q * dy;
            } else {
                stack.extend(cell.children..cell.children + 4);
            }
        }
        (force, z)
    }
}

/// Runs t-SNE; deterministic for `seed` (any number of threads).
pub fn barnes_hut_tsne(
    x: &[f64],
    n: usize,
    d: usize,
    perplexity: f64,
    iterations: usize,
    seed: u64,
) -> Vec<[f64; 2]> {
    let p = input_similarities(x, n, d, perplexity);
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let normal = Normal::new(0.0, 1e-4).expect("a valid normal");
    let mut y: Vec<[f64; 2]> = (0..n)
        .map(|_| [normal.sample(&mut rng), normal.sample(&mut rng)])
        .collect();
    let mut velocity = vec![[0.0; 2]; n];
    let mut gains = vec![[1.0f64; 2]; n];
    for it in 0..iterations {
        let exaggeration = if it < EXAGGERATION_ITERATIONS {
            EXAGGERATION
        } else {
            1.0
        };
        let momentum = if it < EXAGGERATION_ITERATIONS {
            0.5
        } else {
            0.8
        };
        let tree = QuadTree::build(&y);
        let forces: Vec<([f64; 2], [f64; 2], f64)> = (0..n)
            .into_par_iter()
            .with_min_len(n.div_ceil(2 * rayon::current_num_threads()).max(64))
            .map_init(
                || Vec::with_capacity(256),
                |stack, i| {
                    let yi = y[i];
                    let mut attract = [0.0; 2];
                    for &(j, pij) in &p[i] {
                        let dx = yi[0] - y[j][0];
                        let dy = yi[1] - y[j][1];
                        let q = 1.0 / (1.0 + dx * dx + dy * dy);
                        attract[0] += exaggeration * pij * q * dx;
                        attract[1] += exaggeration * pij * q * dy;
                    }
                    let (repulse, z) = tree.repulsion(i, yi, stack);
                    (attract, repulse, z)
                },
            )
            .collect();
        let z: f64 = forces.iter().map(|f| f.2).sum::<f64>().max(1e-300);
        for i in 0..n {
            let (a, r, _) = forces[i];
            for c in 0..2 {
                // As in bhtsne: the factor 4 of the gradient is folded into the learning rate.
                let grad = a[c] - r[c] / z;
                let same = (grad > 0.0) == (velocity[i][c] > 0.0);
                gains[i][c] = if same {
                    (gains[i][c] * 0.8).max(0.01)
                } else {
                    gains[i][c] + 0.2
                };
                velocity[i][c] = momentum * velocity[i][c] - LEARNING_RATE * gains[i][c] * grad;
                y[i][c] += velocity[i][c];
            }
        }
        let mean = y.iter().fold([0.0; 2], |m, p| [m[0] + p[0], m[1] + p[1]]);
        let mean = [mean[0] / n as f64, mean[1] / n as f64];
        y.iter_mut().for_each(|p| {
            p[0] -= mean[0];
            p[1] -= mean[1];
        });
    }
    y
}
