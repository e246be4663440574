//! Barnes–Hut t-SNE in 2-D (van der Maaten 2014), written here so that it is deterministic for
//! a seed and parallel (rayon): exact k-nearest neighbours (k = 3 · perplexity), per-point
//! perplexity calibration, symmetric sparse P, early exaggeration 12 for 250 iterations,
//! momentum 0.5 → 0.8, gains, learning rate 200, and a quadtree for the repulsive forces
//! (θ = 0.5).
//!
//! The quadtree is walked once per *group* of nearby points (a cell of at most
//! [`GROUP_SIZE`] points) instead of once per point (Barnes 1990): a cell is summarized for
//! the whole group when it is small seen from the group's nearest possible point,
//! `2 half < θ (d − r)` with `d` the distance from the group's centre of mass to the cell's
//! and `r` the group's radius. That implies the per-point criterion `2 half < θ d_i` for
//! every point of the group, so each summary is at least as accurate as the per-point walk's;
//! the group's own points interact exactly.

use rand::SeedableRng as _;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

const THETA: f64 = 0.5;
const EXAGGERATION: f64 = 12.0;
const EXAGGERATION_ITERATIONS: usize = 250;
const LEARNING_RATE: f64 = 200.0;
/// Largest number of points that share one walk of the tree.
const GROUP_SIZE: usize = 32;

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
    /// The parent cell (`usize::MAX` for the root).
    parent: usize,
    /// The point of a leaf holding exactly one.
    point: usize,
}

struct QuadTree {
    cells: Vec<Cell>,
    /// Points that landed on an occupied leaf at the depth limit (coincident), by leaf.
    coincident: Vec<(usize, usize)>,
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
            parent: usize::MAX,
            point: usize::MAX,
        };
        let mut tree = QuadTree {
            cells: vec![root],
            coincident: Vec::new(),
        };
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
            self.coincident.push((cell, i));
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
                    parent: cell,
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

    /// The groups: the highest cells holding at most [`GROUP_SIZE`] points, each with its
    /// points (every point is in exactly one group).
    fn groups(&self) -> Vec<(usize, Vec<usize>)> {
        let mut groups = Vec::new();
        let mut stack = vec![0];
        while let Some(c) = stack.pop() {
            let cell = &self.cells[c];
            if cell.count == 0 {
                continue;
            }
            if cell.count <= GROUP_SIZE || cell.children == 0 {
                let mut points = Vec::with_capacity(cell.count);
                self.collect_points(c, &mut points);
                groups.push((c, points));
            } else {
                stack.extend(cell.children..cell.children + 4);
            }
        }
        groups
    }

    fn collect_points(&self, c: usize, out: &mut Vec<usize>) {
        let cell = &self.cells[c];
        if cell.children == 0 {
            if cell.point != usize::MAX {
                out.push(cell.point);
            }
            // A leaf of coincident points names its first point; the others are listed apart.
            if cell.count > 1 {
                out.extend(
                    self.coincident
                        .iter()
                        .filter(|(leaf, _)| *leaf == c)
                        .map(|(_, i)| *i),
                );
            }
            return;
        }
        for q in 0..4 {
            self.collect_points(cell.children + q, out);
        }
    }

    /// Repulsive forces (unnormalized) and shares of Z of a group's points, by one walk of
    /// the tree for the whole group.
    fn group_repulsion(
        &self,
        group: usize,
        points: &[usize],
        y: &[[f64; 2]],
        stack: &mut Vec<usize>,
        out: &mut Vec<([f64; 2], f64)>,
    ) {
        out.clear();
        out.resize(points.len(), ([0.0; 2], 0.0));
        let g = self.cells[group].mass;
        let radius = points
            .iter()
            .map(|&i| ((y[i][0] - g[0]).powi(2) + (y[i][1] - g[1]).powi(2)).sqrt())
            .fold(0.0, f64::max);
        let mut ancestors = [usize::MAX; 64];
        let mut depth = 0;
        let mut a = self.cells[group].parent;
        while a != usize::MAX && depth < ancestors.len() {
            ancestors[depth] = a;
            depth += 1;
            a = self.cells[a].parent;
        }
        let ancestors = &ancestors[..depth];
        // The group's own points, exactly.
        for (k, &i) in points.iter().enumerate() {
            for &j in points {
                if j == i {
                    continue;
                }
                let dx = y[i][0] - y[j][0];
                let dy = y[i][1] - y[j][1];
                let q = 1.0 / (1.0 + dx * dx + dy * dy);
                let o = &mut out[k];
                o.1 += q;
                o.0[0] += q * q * dx;
                o.0[1] += q * q * dy;
            }
        }
        let apply = |mass: [f64; 2], count: f64, out: &mut Vec<([f64; 2], f64)>| {
            for (k, &i) in points.iter().enumerate() {
                let dx = y[i][0] - mass[0];
                let dy = y[i][1] - mass[1];
                let q = 1.0 / (1.0 + dx * dx + dy * dy);
                let o = &mut out[k];
                o.1 += count * q;
                o.0[0] += count * q * q * dx;
                o.0[1] += count * q * q * dy;
            }
        };
        stack.clear();
        stack.push(0);
        while let Some(c) = stack.pop() {
            let cell = &self.cells[c];
            if cell.count == 0 || c == group {
                continue;
            }
            if ancestors.contains(&c) {
                stack.extend(cell.children..cell.children + 4);
                continue;
            }
            if cell.children == 0 {
                apply(cell.mass, cell.count as f64, out);
                continue;
            }
            let d = ((g[0] - cell.mass[0]).powi(2) + (g[1] - cell.mass[1]).powi(2)).sqrt();
            let gap = d - radius;
            if gap > 0.0 && 2.0 * cell.half < THETA * gap {
                apply(cell.mass, cell.count as f64, out);
            } else {
                stack.extend(cell.children..cell.children + 4);
            }
        }
    }

    /// Repulsive force on point `i` (unnormalized) and its share of Z (the per-point walk:
    /// the test oracle of the grouped one).
    #[cfg(test)]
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

/// Benchmark input: `points` points in `dims` dims around 10 Gaussian centres (spread 8,
/// unit noise), point `i` in cluster `i % 10`; returns the points (row-major) and labels.
pub fn clustered_points(points: usize, dims: usize, seed: u64) -> (Vec<f64>, Vec<usize>) {
    use rand::Rng as _;
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let centres: Vec<Vec<f64>> = (0..10)
        .map(|_| {
            (0..dims)
                .map(|_| 8.0 * rng.sample::<f64, _>(rand_distr::StandardNormal))
                .collect()
        })
        .collect();
    let mut x = Vec::with_capacity(points * dims);
    let mut labels = Vec::with_capacity(points);
    for i in 0..points {
        let c = i % centres.len();
        labels.push(c);
        x.extend(
            centres[c]
                .iter()
                .map(|m| m + rng.sample::<f64, _>(rand_distr::StandardNormal)),
        );
    }
    (x, labels)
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
        let groups = tree.groups();
        let repulsion: Vec<(usize, [f64; 2], f64)> = groups
            .par_iter()
            .map_init(
                || (Vec::with_capacity(256), Vec::new()),
                |(stack, out), (cell, points)| {
                    tree.group_repulsion(*cell, points, &y, stack, out);
                    points
                        .iter()
                        .zip(out.iter())
                        .map(|(&i, &(f, z))| (i, f, z))
                        .collect::<Vec<_>>()
                },
            )
            .flatten_iter()
            .collect();
        let mut repulse = vec![([0.0; 2], 0.0); n];
        for (i, f, z) in repulsion {
            repulse[i] = (f, z);
        }
        let forces: Vec<([f64; 2], [f64; 2], f64)> = (0..n)
            .into_par_iter()
            .with_min_len(n.div_ceil(2 * rayon::current_num_threads()).max(64))
            .map(|i| {
                let yi = y[i];
                let mut attract = [0.0; 2];
                for &(j, pij) in &p[i] {
                    let dx = yi[0] - y[j][0];
                    let dy = yi[1] - y[j][1];
                    let q = 1.0 / (1.0 + dx * dx + dy * dy);
                    attract[0] += exaggeration * pij * q * dx;
                    attract[1] += exaggeration * pij * q * dy;
                }
                (attract, repulse[i].0, repulse[i].1)
            })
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Exact repulsive force and share of Z of every point.
    fn exact(y: &[[f64; 2]]) -> Vec<([f64; 2], f64)> {
        (0..y.len())
            .map(|i| {
                let mut f = [0.0; 2];
                let mut z = 0.0;
                for j in (0..y.len()).filter(|&j| j != i) {
                    let dx = y[i][0] - y[j][0];
                    let dy = y[i][1] - y[j][1];
                    let q = 1.0 / (1.0 + dx * dx + dy * dy);
                    z += q;
                    f[0] += q * q * dx;
                    f[1] += q * q * dy;
                }
                (f, z)
            })
            .collect()
    }

    #[test]
    fn the_grouped_walk_is_as_accurate_as_the_per_point_walk() {
        use rand::Rng as _;
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        // Clusters of different spreads, and two coincident points.
        let mut y: Vec<[f64; 2]> = (0..3000)
            .map(|i| {
                let c = (i % 5) as f64;
                let s = 0.5 + c;
                [
                    10.0 * c + s * rng.sample::<f64, _>(rand_distr::StandardNormal),
                    -4.0 * c + s * rng.sample::<f64, _>(rand_distr::StandardNormal),
                ]
            })
            .collect();
        y[7] = y[8];
        let tree = QuadTree::build(&y);
        let truth = exact(&y);
        let mut grouped = vec![([0.0; 2], 0.0); y.len()];
        let (mut stack, mut out) = (Vec::new(), Vec::new());
        let groups = tree.groups();
        let mut seen = vec![0; y.len()];
        for (cell, points) in &groups {
            assert!(points.len() <= GROUP_SIZE || tree.cells[*cell].children == 0);
            tree.group_repulsion(*cell, points, &y, &mut stack, &mut out);
            for (&i, o) in points.iter().zip(&out) {
                grouped[i] = *o;
                seen[i] += 1;
            }
        }
        assert!(seen.iter().all(|&s| s == 1), "every point is in one group");
        let error = |a: &[([f64; 2], f64)]| {
            let (mut ef, mut nf, mut ez, mut nz) = (0.0, 0.0, 0.0, 0.0);
            for (i, (f, z)) in a.iter().enumerate() {
                let (tf, tz) = truth[i];
                ef += (f[0] - tf[0]).powi(2) + (f[1] - tf[1]).powi(2);
                nf += tf[0].powi(2) + tf[1].powi(2);
                ez += (z - tz).abs();
                nz += tz;
            }
            ((ef / nf).sqrt(), ez / nz)
        };
        let per_point: Vec<([f64; 2], f64)> = (0..y.len())
            .map(|i| tree.repulsion(i, y[i], &mut stack))
            .collect();
        let (gf, gz) = error(&grouped);
        let (pf, pz) = error(&per_point);
        eprintln!("grouped: force {gf:.2e} Z {gz:.2e}; per point: force {pf:.2e} Z {pz:.2e}");
        assert!(
            gf < 2e-2 && gz < 1e-2,
            "grouped: force {gf:.2e}, Z {gz:.2e}"
        );
        assert!(
            gf <= pf * 1.05 && gz <= pz * 1.05,
            "grouped force {gf:.2e} Z {gz:.2e}, per point force {pf:.2e} Z {pz:.2e}"
        );
    }
}
