//! Dynamically consistent null-space projection (Eqs. 8–11), the modified Jacobian of
//! Algorithm 1, and the priority levels of Algorithm 2.
//!
//! For a task Jacobian J (m×N) and inertia M, the dynamically consistent inverse is
//! `J̄ = M⁻¹ Jᵀ (J M⁻¹ Jᵀ)⁺` and the projector `N = I − Jᵀ J̄ᵀ`, so that `J M⁻¹ N = 0`: torques
//! projected through N cause no task-space acceleration. The pseudo-inverse is taken on the
//! eigen-decomposition of the symmetric `J M⁻¹ Jᵀ`, dropping eigenvalues below a relative
//! tolerance: redundant rows (two contacts with the same Jacobian), zero rows (a contact on
//! the fixed base) and rank-deficient configurations give a finite projector onto the
//! remaining task space instead of NaN.
use nalgebra::{DMatrix, DVector, SymmetricEigen};

use super::linalg::Chol;

/// The inertia matrix factorised once per step, used for every M⁻¹ product.
#[derive(Debug, Clone)]
pub struct Inertia {
    chol: Chol,
}

impl Inertia {
    /// Factorises M; `None` when it is not symmetric positive definite.
    pub fn new(mass: &DMatrix<f64>) -> Option<Self> {
        Chol::new(mass).map(|chol| Self { chol })
    }

    /// M⁻¹ v.
    pub fn solve_vec(&self, v: &DVector<f64>) -> DVector<f64> {
        self.chol.solve_vec(v)
    }

    /// M⁻¹ B for every column of B (N×k).
    pub fn solve_matrix(&self, b: DMatrix<f64>) -> DMatrix<f64> {
        self.chol.solve_columns(b)
    }

    /// M⁻¹ Jᵀ for a task Jacobian J (m×N); returns N×m.
    pub fn solve_jt(&self, jac: &DMatrix<f64>) -> DMatrix<f64> {
        self.chol.solve_columns(jac.transpose())
    }
}

/// The (pseudo-)inverse of a task inertia A = J M⁻¹ Jᵀ: its Cholesky factor when A is well
/// conditioned, else the eigen-decomposition pseudo-inverse as a matrix.
#[derive(Debug, Clone)]
pub enum TaskInverse {
    /// A is well conditioned: A⁻¹ v by two triangular solves.
    Factor(Chol),
    /// A is singular or ill conditioned: A⁺ as a matrix.
    Pinv(DMatrix<f64>),
}

impl TaskInverse {
    /// Decides how to invert `a` (see [`symmetric_pinv`] for the criterion).
    pub fn new(a: &DMatrix<f64>, tolerance: f64) -> Self {
        let m = a.nrows();
        let diag_max = a.diagonal().iter().cloned().fold(0.0_f64, f64::max);
        if !(diag_max > 0.0) || !diag_max.is_finite() {
            return TaskInverse::Pinv(DMatrix::zeros(m, m));
        }
        if let Some(chol) = Chol::new(a) {
            if chol.min_pivot() > tolerance.sqrt() * diag_max {
                return TaskInverse::Factor(chol);
            }
        }
        TaskInverse::Pinv(symmetric_pinv_eigen(a, tolerance))
    }

    /// A⁺ v.
    pub fn apply(&self, v: &DVector<f64>) -> DVector<f64> {
        match self {
            TaskInverse::Factor(c) => c.solve_vec(v),
            TaskInverse::Pinv(p) => p * v,
        }
    }

    /// A⁺ as a matrix.
    pub fn matrix(&self) -> DMatrix<f64> {
        match self {
            TaskInverse::Factor(c) => c.inverse(),
            TaskInverse::Pinv(p) => p.clone(),
        }
    }
}

/// A task's projector in factored form: `N τ = τ − Jᵀ A⁺ J M⁻¹ τ` with `A = J M⁻¹ Jᵀ`.
#[derive(Debug, Clone)]
pub struct Projector {
    jac: DMatrix<f64>,
    /// M⁻¹ Jᵀ (N×m).
    minv_jt: DMatrix<f64>,
    /// A⁺.
    a_pinv: TaskInverse,
}

impl Projector {
    /// The projector of an empty task: the identity.
    pub fn identity(dof: usize) -> Self {
        Self {
            jac: DMatrix::zeros(0, dof),
            minv_jt: DMatrix::zeros(dof, 0),
            a_pinv: TaskInverse::Pinv(DMatrix::zeros(0, 0)),
        }
    }

    /// The projector of task Jacobian `jac` (m×N).
    pub fn new(jac: DMatrix<f64>, inertia: &Inertia, tolerance: f64) -> Self {
        if jac.nrows() == 0 {
            return Self::identity(jac.ncols());
        }
        let minv_jt = inertia.solve_jt(&jac);
        Self::from_parts(jac, minv_jt, tolerance)
    }

    /// The projector of `jac` given M⁻¹ Jᵀ already computed.
    pub fn from_parts(jac: DMatrix<f64>, minv_jt: DMatrix<f64>, tolerance: f64) -> Self {
        if jac.nrows() == 0 {
            return Self::identity(jac.ncols());
        }
        let a = &jac * &minv_jt;
        let a_pinv = TaskInverse::new(&a, tolerance);
        Self {
            jac,
            minv_jt,
            a_pinv,
        }
    }

    /// Number of task rows.
    pub fn rows(&self) -> usize {
        self.jac.nrows()
    }

    /// N τ = τ − Jᵀ (A⁺ (J M⁻¹ τ)); J M⁻¹ τ = (M⁻¹ Jᵀ)ᵀ τ since M is symmetric.
    pub fn apply(&self, tau: &DVector<f64>) -> DVector<f64> {
        self.apply_with_lambda(tau).0
    }

    /// N τ and the task force λ = A⁺ J M⁻¹ τ removed from it (N τ = τ − Jᵀ λ).
    pub fn apply_with_lambda(&self, tau: &DVector<f64>) -> (DVector<f64>, DVector<f64>) {
        if self.rows() == 0 {
            return (tau.clone(), DVector::zeros(0));
        }
        let task_acc = self.minv_jt.tr_mul(tau);
        let lambda = self.a_pinv.apply(&task_acc);
        (tau - self.jac.tr_mul(&lambda), lambda)
    }

    /// M⁻¹ Jᵀ λ, the joint acceleration a task force λ causes.
    pub fn acceleration_of(&self, lambda: &DVector<f64>) -> DVector<f64> {
        if self.rows() == 0 {
            return DVector::zeros(self.jac.ncols());
        }
        &self.minv_jt * lambda
    }

    /// The full N×N matrix N = I − Jᵀ A⁺ J M⁻¹ (for logging and verification).
    pub fn matrix(&self) -> DMatrix<f64> {
        let n = self.jac.ncols();
        if self.rows() == 0 {
            return DMatrix::identity(n, n);
        }
        let jbar_t = self.a_pinv.matrix() * self.minv_jt.transpose();
        DMatrix::identity(n, n) - self.jac.tr_mul(&jbar_t)
    }
}

/// Pseudo-inverse of a symmetric positive semi-definite matrix, dropping eigenvalues below
/// `tolerance × λ_max` (and every eigenvalue when λ_max is not positive).
///
/// Fast path: when the Cholesky factorisation succeeds with every pivot above
/// `tolerance × max diagonal` (a well-conditioned task), the exact inverse from the factor
/// is returned; otherwise the eigen-decomposition decides which directions to keep.
pub fn symmetric_pinv(a: &DMatrix<f64>, tolerance: f64) -> DMatrix<f64> {
    TaskInverse::new(a, tolerance).matrix()
}

/// The eigen-decomposition path of [`symmetric_pinv`].
pub fn symmetric_pinv_eigen(a: &DMatrix<f64>, tolerance: f64) -> DMatrix<f64> {
    let m = a.nrows();
    // Symmetrise against round-off before the decomposition.
    let sym = (a + a.transpose()) * 0.5;
    let eig = SymmetricEigen::new(sym);
    let lmax = eig.eigenvalues.iter().cloned().fold(0.0_f64, f64::max);
    let mut out = DMatrix::zeros(m, m);
    if !(lmax > 0.0) || !lmax.is_finite() {
        return out;
    }
    let cut = tolerance * lmax;
    for k in 0..m {
        let l = eig.eigenvalues[k];
        if l > cut {
            let v = eig.eigenvectors.column(k);
            out += (v * v.transpose()) / l;
        }
    }
    out
}

/// Result of Algorithm 1: the rows of the modified Jacobian J_τ0 and its projector.
#[derive(Debug, Clone)]
pub struct ContactProjection {
    /// The projector N_τ0.
    pub projector: Projector,
    /// Indices (into the list of undesired contacts) whose rows were added to J_τ0.
    pub blocking: Vec<usize>,
    /// N_τ0 τ_0.
    pub projected: DVector<f64>,
}

/// Algorithm 1. `desired_rows` are the contact Jacobians nᵢᵀJⁱ of C∩D (one row each),
/// `undesired_rows` those of C\D. An undesired row joins J_τ0 when the torques would
/// accelerate its contact point into the surface (`Jⁱ M⁻¹ τ > 0`). With `iterate`, the test
/// is repeated on the projected torques until none is pushed, which makes Eq. 9 hold for
/// the torques actually applied.
pub fn contact_projection(
    desired_rows: &[DVector<f64>],
    undesired_rows: &[DVector<f64>],
    tau0: &DVector<f64>,
    inertia: &Inertia,
    tolerance: f64,
    iterate: bool,
) -> ContactProjection {
    let dof = tau0.len();
    // M⁻¹ of every row and of τ_0, in one multi-column solve: the iterations below only
    // recombine them.
    let all: Vec<&DVector<f64>> = desired_rows
        .iter()
        .chain(undesired_rows)
        .chain(std::iter::once(tau0))
        .collect();
    let rhs = DMatrix::from_fn(dof, all.len(), |r, c| all[c][r]);
    let solved = inertia.solve_matrix(rhs);
    let column = |c: usize| -> DVector<f64> { solved.column(c).into_owned() };
    let minv_desired: Vec<DVector<f64>> = (0..desired_rows.len()).map(column).collect();
    let minv_undesired: Vec<DVector<f64>> = (0..undesired_rows.len())
        .map(|i| column(desired_rows.len() + i))
        .collect();
    let minv_tau0 = column(all.len() - 1);
    let mut blocking: Vec<usize> = (0..undesired_rows.len())
        .filter(|&i| undesired_rows[i].dot(&minv_tau0) > 0.0)
        .collect();
    loop {
        let picked: Vec<(&DVector<f64>, &DVector<f64>)> = desired_rows
            .iter()
            .zip(&minv_desired)
            .chain(
                blocking
                    .iter()
                    .map(|&i| (&undesired_rows[i], &minv_undesired[i])),
            )
            .collect();
        let mut jac = DMatrix::zeros(picked.len(), dof);
        let mut minv_jt = DMatrix::zeros(dof, picked.len());
        for (r, (row, minv_row)) in picked.iter().enumerate() {
            jac.row_mut(r).copy_from(&row.transpose());
            minv_jt.column_mut(r).copy_from(minv_row);
        }
        let projector = Projector::from_parts(jac, minv_jt, tolerance);
        let (projected, lambda) = projector.apply_with_lambda(tau0);
        if !iterate {
            return ContactProjection {
                projector,
                blocking,
                projected,
            };
        }
        // M⁻¹ N τ_0 = M⁻¹ τ_0 − M⁻¹ Jᵀ λ.
        let minv_proj = &minv_tau0 - projector.acceleration_of(&lambda);
        // A small positive slack keeps round-off from re-adding rows forever.
        let scale = minv_proj.amax().max(f64::MIN_POSITIVE);
        let newly: Vec<usize> = (0..undesired_rows.len())
            .filter(|i| !blocking.contains(i))
            .filter(|&i| {
                undesired_rows[i].dot(&minv_proj) > 1e-12 * scale * undesired_rows[i].amax()
            })
            .collect();
        if newly.is_empty() {
            return ContactProjection {
                projector,
                blocking,
                projected,
            };
        }
        blocking.extend(newly);
        blocking.sort_unstable();
    }
}
