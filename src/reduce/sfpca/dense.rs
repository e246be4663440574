//! The N × N form of the SFPCA gradient (eigenvectors of Z Zᵀ, all N of them), kept as the
//! test oracle of the thin-SVD form in `objective.rs`: same objective, same gradient.

use faer::Mat;

use super::objective::SfpcaObjective;
use crate::reduce::error::ReduceError;
use crate::reduce::spectrum::top_eigen;

impl SfpcaObjective<'_> {
    pub(super) fn evaluate_dense(&self, w: &[f64]) -> Result<(f64, Vec<f64>), ReduceError> {
        let (n, d) = (self.set.len(), self.set.dims);
        let m = self.a_bar.ncols();
        let p = self.dims;
        let z = Mat::<f64>::from_fn(n, m, |i, j| self.a_bar[(i, j)] * w[j % d]);
        let (q, lambda) = top_eigen(&z)?;
        let qp = q.subcols(0, p);
        let s = qp * (qp.transpose() * &z);
        let st = s.transpose().to_owned();
        let (loss, per_clip) = self.clip_losses(&st, w, true);
        let (g_st, mut grad) = self.reconstruction_gradient(&st, w, &per_clip);
        let g_s = g_st.transpose();
        let e = g_s * z.transpose();
        let e_sym = &e + e.transpose();
        let et = q.transpose() * &e_sym * &q;
        let mut f_tilde = Mat::<f64>::zeros(n, n);
        for i in 0..p {
            for j in p..n {
                let gap = lambda[i] - lambda[j];
                if gap > 1e-14 * lambda[0] {
                    f_tilde[(j, i)] = et[(j, i)] / gap;
                }
            }
        }
        let phi = &q * &f_tilde * q.transpose();
        let g_z = qp * (qp.transpose() * g_s) + (&phi + phi.transpose()) * &z;
        self.add_coordinate_gradient(&g_z, &mut grad);
        Ok((loss, grad))
    }
}

#[cfg(test)]
mod tests {
    use crate::database::{DatabaseConfig, NoProgress, build_database};
    use crate::reduce::{FunctionalSet, sfpca_objective};

    fn relative(a: f64, b: f64) -> f64 {
        (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
    }

    /// The thin-SVD objective and gradient equal the N × N form to 1e-9, with fewer clips than
    /// coordinates (no null space) and with more (the clips repeated: a null space of Z Zᵀ).
    #[test]
    fn the_thin_svd_gradient_equals_the_dense_one() {
        let dir = tempfile::tempdir().unwrap();
        let toml = crate::demo::write_demo_database(dir.path()).unwrap();
        let db = build_database(&DatabaseConfig::from_path(&toml).unwrap(), &NoProgress).unwrap();
        let set = FunctionalSet::from_primitive(&db.primitives[0], None);
        let m = set.basis_size() * set.dims;
        let copies = m / set.len() + 2;
        let repeated: Vec<usize> = (0..copies).flat_map(|_| 0..set.len()).collect();
        let tall = set.subset(&repeated);
        assert!(
            set.len() < m && tall.len() > m,
            "{} / {} clips, M = {m}",
            set.len(),
            tall.len()
        );
        for (set, dims) in [(&set, 2), (&set, 5), (&tall, 3)] {
            let objective = sfpca_objective(set, dims);
            let w: Vec<f64> = (0..set.dims)
                .map(|i| 0.5 + 1.5 * ((i * 37 % 17) as f64 / 16.0))
                .collect();
            let (f, g) = objective.evaluate(&w, true).unwrap();
            let g = g.unwrap();
            let (f_dense, g_dense) = objective.evaluate_dense(&w).unwrap();
            eprintln!(
                "N = {}, dims {dims}: objective {:e}",
                set.len(),
                relative(f, f_dense)
            );
            assert!(
                relative(f, f_dense) < 1e-9,
                "N = {}, dims {dims}: {f} vs {f_dense}",
                set.len()
            );
            let norm = g_dense.iter().map(|v| v * v).sum::<f64>().sqrt();
            let worst = g
                .iter()
                .zip(&g_dense)
                .map(|(a, b)| (a - b).abs() / norm)
                .fold(0.0, f64::max);
            eprintln!("N = {}, dims {dims}: gradient {worst:e}", set.len());
            assert!(
                worst < 1e-9,
                "N = {}, dims {dims}: gradient differs by {worst:e}",
                set.len()
            );
        }
    }
}
