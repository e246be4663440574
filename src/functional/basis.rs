//! Cubic B-spline basis on [0, 1] with clamped, equally spaced knots (Cox–de Boor), and its
//! Gram matrix `G = ∫ φ φᵀ dt` for the functional inner product (paper eq. 5).

use faer::Mat;

/// Spline degree (cubic).
pub const DEGREE: usize = 3;

/// A clamped cubic B-spline basis with `size` functions on [0, 1].
///
/// ```
/// use motion_atlas::functional::BSplineBasis;
/// let basis = BSplineBasis::new(6).unwrap();
/// // The basis is a partition of unity.
/// let sum: f64 = (0..6).map(|k| basis.value(k, 0.37)).sum();
/// assert!((sum - 1.0).abs() < 1e-12);
/// ```
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BSplineBasis {
    size: usize,
    knots: Vec<f64>,
}

impl BSplineBasis {
    /// `size` ≥ 4 basis functions (`size - 2` equally spaced breakpoints).
    pub fn new(size: usize) -> Option<BSplineBasis> {
        if size < DEGREE + 1 {
            return None;
        }
        let inner = size - DEGREE + 1; // breakpoints including 0 and 1
        let mut knots = vec![0.0; DEGREE];
        knots.extend((0..inner).map(|i| i as f64 / (inner - 1) as f64));
        knots.extend(std::iter::repeat_n(1.0, DEGREE));
        Some(BSplineBasis { size, knots })
    }

    /// Number of basis functions K.
    pub fn size(&self) -> usize {
        self.size
    }

    /// The full knot vector (length K + 4).
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// The distinct breakpoints 0 = u_0 < ... < u_m = 1.
    pub fn breakpoints(&self) -> &[f64] {
        &self.knots[DEGREE..self.knots.len() - DEGREE]
    }

    /// The knot span containing `t` and the 4 basis values that are non-zero there
    /// (functions `span - 3 ..= span`).
    pub fn nonzero(&self, t: f64) -> (usize, [f64; DEGREE + 1]) {
        let t = t.clamp(0.0, 1.0);
        let k = &self.knots;
        // Last span is closed on the right.
        let mut span = DEGREE;
        while span + 1 < self.size && k[span + 1] <= t {
            span += 1;
        }
        // Cox–de Boor, triangular scheme (The NURBS Book, A2.2).
        let mut n = [0.0; DEGREE + 1];
        let mut left = [0.0; DEGREE + 1];
        let mut right = [0.0; DEGREE + 1];
        n[0] = 1.0;
        for j in 1..=DEGREE {
            left[j] = t - k[span + 1 - j];
            right[j] = k[span + j] - t;
            let mut saved = 0.0;
            for r in 0..j {
                let denom = right[r + 1] + left[j - r];
                let temp = if denom != 0.0 { n[r] / denom } else { 0.0 };
                n[r] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            n[j] = saved;
        }
        (span, n)
    }

    /// Value of basis function `k` at `t`.
    pub fn value(&self, k: usize, t: f64) -> f64 {
        let (span, n) = self.nonzero(t);
        if k + DEGREE >= span && k <= span {
            n[k + DEGREE - span]
        } else {
            0.0
        }
    }

    /// The T × K design matrix at `t_i = i / (T - 1)` (the canonical frames).
    pub fn design_matrix(&self, frames: usize) -> Mat<f64> {
        let mut b = Mat::<f64>::zeros(frames, self.size);
        for i in 0..frames {
            let t = if frames > 1 {
                i as f64 / (frames - 1) as f64
            } else {
                0.0
            };
            let (span, n) = self.nonzero(t);
            for (r, v) in n.iter().enumerate() {
                b[(i, span - DEGREE + r)] = *v;
            }
        }
        b
    }

    /// The Gram matrix `G_kl = ∫_0^1 φ_k(t) φ_l(t) dt`, exact: 4-point Gauss–Legendre on each
    /// knot span integrates the degree-6 products exactly.
    pub fn gram(&self) -> Mat<f64> {
        const X: [f64; 4] = [
            -0.861_136_311_594_052_6,
            -0.339_981_043_584_856_3,
            0.339_981_043_584_856_3,
            0.861_136_311_594_052_6,
        ];
        const W: [f64; 4] = [
            0.347_854_845_137_453_9,
            0.652_145_154_862_546_1,
            0.652_145_154_862_546_1,
            0.347_854_845_137_453_9,
        ];
        let mut g = Mat::<f64>::zeros(self.size, self.size);
        for pair in self.breakpoints().windows(2) {
            let (a, b) = (pair[0], pair[1]);
            let half = 0.5 * (b - a);
            for (x, w) in X.iter().zip(W) {
                let t = 0.5 * (a + b) + half * x;
                let (span, n) = self.nonzero(t);
                for r in 0..=DEGREE {
                    for s in 0..=DEGREE {
                        g[(span - DEGREE + r, span - DEGREE + s)] += half * w * n[r] * n[s];
                    }
                }
            }
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partition_of_unity_and_clamped_ends() {
        let b = BSplineBasis::new(9).unwrap();
        for i in 0..=100 {
            let t = i as f64 / 100.0;
            let s: f64 = (0..9).map(|k| b.value(k, t)).sum();
            assert!((s - 1.0).abs() < 1e-12, "t={t}: {s}");
        }
        assert_eq!(b.value(0, 0.0), 1.0);
        assert_eq!(b.value(8, 1.0), 1.0);
    }

    #[test]
    fn gram_matches_numerical_quadrature() {
        let b = BSplineBasis::new(7).unwrap();
        let g = b.gram();
        // Composite Simpson with many intervals on each knot span.
        let n = 2000;
        for k in 0..7 {
            for l in 0..7 {
                let mut total = 0.0;
                for pair in b.breakpoints().windows(2) {
                    let (a, c) = (pair[0], pair[1]);
                    let h = (c - a) / n as f64;
                    let f = |t: f64| b.value(k, t.min(c - 1e-15)) * b.value(l, t.min(c - 1e-15));
                    let mut s = f(a) + f(c - 1e-15);
                    for i in 1..n {
                        let t = a + i as f64 * h;
                        s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(t);
                    }
                    total += s * h / 3.0;
                }
                assert!(
                    (total - g[(k, l)]).abs() < 1e-9,
                    "G[{k},{l}] {} vs {total}",
                    g[(k, l)]
                );
            }
        }
    }

    #[test]
    fn too_few_functions_is_none() {
        assert!(BSplineBasis::new(3).is_none());
        assert!(BSplineBasis::new(4).is_some());
    }
}
