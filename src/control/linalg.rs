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
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl Chol {
    /// Factorises the lower triangle of `a`; `None` when a pivot is not positive or finite.
    pub fn new(a: &DMatrix<f64>) -> Option<Self> {
        let n = a.nrows();
        debug_assert_eq!(n, a.ncols());
        let mut l = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..=i {
                let s = a[(i, j)] - dot(&l[i * n..i * n + j], &l[j * n..j * n + j]);
                if i == j {
                    if !(s > 0.0) || !s.is_finite() {
                        return None;
                    }
                    l[i * n + i] = s.sqrt();
                } else {
                    l[i * n + j] = s / l[j * n + j];
                }
            }
        }
        let mut lt = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..=i {
                lt[j * n + i] = l[i * n + j];
            }
        }
        Some(Self { n, l, lt })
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
            let row = &self.l[i * n..i * n + i + 1];
            let s = dot(&row[..i], &b[..i]);
            b[i] = (b[i] - s) / row[i];
        }
        // Lᵀ x = y.
        for i in (0..n).rev() {
            let row = &self.lt[i * n + i..(i + 1) * n];
            let s = dot(&row[1..], &b[i + 1..n]);
            b[i] = (b[i] - s) / row[0];
        }
    }

    /// A⁻¹ v.
    pub fn solve_vec(&self, v: &DVector<f64>) -> DVector<f64> {
        let mut out = v.clone();
        self.solve_in_place(out.as_mut_slice());
        out
    }

    /// A⁻¹ B for every column of B.
    pub fn solve_columns(&self, mut b: DMatrix<f64>) -> DMatrix<f64> {
        let n = self.n;
        for c in b.as_mut_slice().chunks_exact_mut(n) {
            self.solve_in_place(c);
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
