//! A small dense Cholesky factorisation for the controller's symmetric positive definite
//! systems (the 23×23 inertia, the m×m task inertias). At these sizes plain loops over
//! contiguous rows beat the generic solvers by a wide margin.
use nalgebra::{DMatrix, DVector};

/// Cholesky factor L of a symmetric positive definite matrix A = L Lᵀ, stored twice
/// (L and Lᵀ, both row-major) so that both triangular solves run over contiguous memory.
#[derive(Debug, Clone)]
pub struct Chol {
    n: usize,
    /// L row-major: row i holds L[i][0..=i] at i·n.
    l: Vec<f64>,
    /// Lᵀ row-major: row i holds L[i..n][i] at i·n.
    lt: Vec<f64>,
    /// 1 / L[i][i]: the solves multiply instead of dividing on their dependency chain.
    inv_diag: Vec<f64>,
}

/// Dot product with four independent accumulators: a single running sum is bound by the
/// floating-point add latency, which dominated the triangular solves.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

impl Chol {
    /// Factorises the lower triangle of `a`; `None` when a pivot is not positive or finite.
    pub fn new(a: &DMatrix<f64>) -> Option<Self> {
        let n = a.nrows();
        debug_assert_eq!(n, a.ncols());
        let mut l = vec![0.0; n * n];
        let mut inv_diag = vec![0.0; n];
        let src = a.as_slice();
        for i in 0..n {
            for j in 0..=i {
                // a is symmetric: a[(i, j)] = a[(j, i)], contiguous in column-major order.
                let s = src[i * n + j] - dot(&l[i * n..i * n + j], &l[j * n..j * n + j]);
                if i == j {
                    if !(s > 0.0) || !s.is_finite() {
                        return None;
                    }
                    let d = s.sqrt();
                    l[i * n + i] = d;
                    inv_diag[i] = 1.0 / d;
                } else {
                    l[i * n + j] = s * inv_diag[j];
                }
            }
        }
        let mut lt = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..=i {
                lt[j * n + i] = l[i * n + j];
            }
        }
        Some(Self { n, l, lt, inv_diag })
    }

    /// Size n.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Smallest squared pivot l_ii².
    pub fn min_pivot(&self) -> f64 {
        (0..self.n)
            .map(|i| self.l[i * self.n + i].powi(2))
            .fold(f64::INFINITY, f64::min)
    }

    /// Solves A x = b in place.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let n = self.n;
        // L y = b.
        for i in 0..n {
            let s = dot(&self.l[i * n..i * n + i], &b[..i]);
            b[i] = (b[i] - s) * self.inv_diag[i];
        }
        // Lᵀ x = y.
        for i in (0..n).rev() {
            let s = dot(&self.lt[i * n + i + 1..(i + 1) * n], &b[i + 1..n]);
            b[i] = (b[i] - s) * self.inv_diag[i];
        }
    }

    /// A⁻¹ v.
    pub fn solve_vec(&self, v: &DVector<f64>) -> DVector<f64> {
        let mut out = v.clone();
        self.solve_in_place(out.as_mut_slice());
        out
    }

    /// A⁻¹ B for every column of B. The columns advance together, row by row, so their
    /// independent dependency chains overlap in the processor.
    pub fn solve_columns(&self, mut b: DMatrix<f64>) -> DMatrix<f64> {
        let n = self.n;
        let data = b.as_mut_slice();
        for i in 0..n {
            let row = &self.l[i * n..i * n + i];
            for c in data.chunks_exact_mut(n) {
                let s = dot(row, &c[..i]);
                c[i] = (c[i] - s) * self.inv_diag[i];
            }
        }
        for i in (0..n).rev() {
            let row = &self.lt[i * n + i + 1..(i + 1) * n];
            for c in data.chunks_exact_mut(n) {
                let s = dot(row, &c[i + 1..n]);
                c[i] = (c[i] - s) * self.inv_diag[i];
            }
        }
        b
    }

    /// A⁻¹.
    pub fn inverse(&self) -> DMatrix<f64> {
        self.solve_columns(DMatrix::identity(self.n, self.n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_and_inverts_spd_systems() {
        let n = 9;
        let b = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 / 11.0 - 0.4);
        let a = &b * b.transpose() + DMatrix::identity(n, n) * 0.3;
        let c = Chol::new(&a).unwrap();
        let inv = c.inverse();
        assert!((&a * &inv - DMatrix::identity(n, n)).amax() < 1e-12);
        let v = DVector::from_fn(n, |i, _| i as f64 - 3.0);
        assert!((&a * c.solve_vec(&v) - &v).amax() < 1e-12);
        let mut bad = a.clone();
        bad[(4, 4)] = -1.0;
        assert!(Chol::new(&bad).is_none());
    }
}
