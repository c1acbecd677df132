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
    ///
    /// Right-looking (outer-product) form on a column-major copy: every update is an axpy
    /// over a contiguous column, which the compiler vectorises.
    pub fn new(a: &DMatrix<f64>) -> Option<Self> {
        let n = a.nrows();
        debug_assert_eq!(n, a.ncols());
        // Column-major working copy; after step k, column k holds L[k..n][k].
        let mut w = a.as_slice().to_vec();
        let mut inv_diag = vec![0.0; n];
        for k in 0..n {
            let d = w[k * n + k];
            if !(d > 0.0) || !d.is_finite() {
                return None;
            }
            let d = d.sqrt();
            let inv = 1.0 / d;
            inv_diag[k] = inv;
            w[k * n + k] = d;
            for x in &mut w[k * n + k + 1..(k + 1) * n] {
                *x *= inv;
            }
            // Trailing update of the lower triangle: A[j..n][j] -= L[j..n][k] · L[j][k].
            let (head, tail) = w.split_at_mut((k + 1) * n);
            let col_k = &head[k * n..(k + 1) * n];
            for j in (k + 1)..n {
                let ljk = col_k[j];
                if ljk == 0.0 {
                    continue;
                }
                let dst = &mut tail[(j - k - 1) * n + j..(j - k) * n];
                for (x, l) in dst.iter_mut().zip(&col_k[j..n]) {
                    *x -= l * ljk;
                }
            }
        }
        // L row-major (l) and Lᵀ row-major (lt = L column-major).
        let mut l = vec![0.0; n * n];
        let mut lt = vec![0.0; n * n];
        for j in 0..n {
            for i in j..n {
                let v = w[j * n + i];
                l[i * n + j] = v;
                lt[j * n + i] = v;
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
