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
//!
//! Every type here keeps its buffers: the controller owns one [`Inertia`], one
//! [`ProjectionWorkspace`] and one [`Projector`] for the joint limits, refilled every step
//! without a heap allocation. The owned-result functions ([`Projector::new`],
//! [`Projector::apply`]) are thin shells around the same code.
use nalgebra::{DMatrix, DMatrixView, DVector, DVectorView, DVectorViewMut, SymmetricEigen};

use super::linalg::{self, nalgebra_dot, reserve_to, Chol, LANES, LANE_DIM};
use super::matmul;
use super::tree::{TreeChol, TreePattern};

/// The inertia matrix factorised once per step, used for every M⁻¹ product.
///
/// With a kinematic tree's pattern ([`Inertia::for_tree`]), an M that has the tree's zeros
/// is factorised from the leaves without fill-in ([`TreeChol`]); any other M (or an
/// inertia without a pattern) gets the dense factor from the root.
#[derive(Debug, Clone, Default)]
pub struct Inertia {
    chol: Chol,
    tree: Option<TreeChol>,
    /// Whether the last factor is `tree`'s (else `chol`'s).
    sparse: bool,
}

impl Inertia {
    /// Factorises M; `None` when it is not symmetric positive definite.
    pub fn new(mass: &DMatrix<f64>) -> Option<Self> {
        let mut inertia = Self::default();
        inertia.factor(mass).then_some(inertia)
    }

    /// An inertia for the tree of `pattern` (not yet factorised).
    pub fn for_tree(pattern: TreePattern) -> Self {
        Self {
            tree: Some(TreeChol::new(pattern)),
            ..Default::default()
        }
    }

    /// Refactorises `self` for M, reusing its buffers; false when M is not symmetric
    /// positive definite.
    pub fn factor(&mut self, mass: &DMatrix<f64>) -> bool {
        let a = mass.as_slice();
        self.sparse = false;
        if let Some(tree) = &mut self.tree {
            if tree.dim() == mass.nrows() && tree.pattern().fits(a) {
                self.sparse = true;
                return tree.factor(a);
            }
        }
        self.chol.factor(mass)
    }

    /// Whether the last factor is the tree's (M had its zeros).
    pub fn is_sparse(&self) -> bool {
        self.sparse
    }

    /// Makes room for an N×N inertia.
    pub fn reserve(&mut self, dof: usize) {
        self.chol.reserve(dof);
    }

    /// M⁻¹ v.
    pub fn solve_vec(&self, v: &DVector<f64>) -> DVector<f64> {
        let mut out = v.clone();
        self.solve_in_place(out.as_mut_slice());
        out
    }

    /// v ← M⁻¹ v.
    pub fn solve_in_place(&self, v: &mut [f64]) {
        match &self.tree {
            Some(tree) if self.sparse => tree.solve_in_place(v),
            _ => self.chol.solve_in_place(v),
        }
    }

    /// v ← M⁻¹ v for the columns of N values stored one after the other in `data`.
    pub fn solve_columns_in_place(&self, data: &mut [f64]) {
        match &self.tree {
            Some(tree) if self.sparse => tree.solve_columns_in_place(data),
            _ => self.chol.solve_columns_in_place(data),
        }
    }

    /// v ← W⁻¹ v for the columns of N values stored one after the other in `data`, where
    /// M = W Wᵀ is the factor (U for the tree, L for the dense one): then
    /// `a M⁻¹ b = (W⁻¹ a) · (W⁻¹ b)` for any a and b, and each column's arithmetic is the
    /// first half of [`Inertia::solve_in_place`]'s.
    pub fn half_solve_columns_in_place(&self, data: &mut [f64]) {
        match &self.tree {
            Some(tree) if self.sparse => tree.forward_columns_in_place(data),
            _ => self.chol.forward_columns_in_place(data),
        }
    }

    /// [`Inertia::half_solve_columns_in_place`] for the columns held as the lanes of `x`
    /// (N ≤ [`LANE_DIM`] rows), each lane bit-identical to its column solved alone.
    pub fn half_solve_lanes_in_place(&self, x: &mut [[f64; LANES]]) {
        match &self.tree {
            Some(tree) if self.sparse => tree.forward_lanes_in_place(x),
            _ => self.chol.forward_lanes_in_place(x),
        }
    }

    /// v ← W⁻ᵀ v (the second half of [`Inertia::solve_in_place`], see
    /// [`Inertia::half_solve_columns_in_place`]).
    pub fn half_solve_t_in_place(&self, v: &mut [f64]) {
        match &self.tree {
            Some(tree) if self.sparse => tree.backward_in_place(v),
            _ => self.chol.backward_in_place(v),
        }
    }

    /// M⁻¹ B for every column of B (N×k).
    pub fn solve_matrix(&self, mut b: DMatrix<f64>) -> DMatrix<f64> {
        self.solve_columns_in_place(b.as_mut_slice());
        b
    }

    /// M⁻¹ Jᵀ for a task Jacobian J (m×N); returns N×m.
    pub fn solve_jt(&self, jac: &DMatrix<f64>) -> DMatrix<f64> {
        self.solve_matrix(jac.transpose())
    }
}

/// The (pseudo-)inverse of a task inertia A = J M⁻¹ Jᵀ: its Cholesky factor when A is well
/// conditioned, else the eigen-decomposition pseudo-inverse as a matrix.
#[derive(Debug, Clone, Default)]
pub struct TaskInverse {
    m: usize,
    /// Whether `chol` holds the factor of A (else `pinv` holds A⁺).
    factored: bool,
    chol: Chol,
    /// A⁺ column-major (m×m) when A is singular or ill conditioned.
    pinv: Vec<f64>,
}

impl TaskInverse {
    /// Decides how to invert `a` (see [`symmetric_pinv`] for the criterion).
    pub fn new(a: &DMatrix<f64>, tolerance: f64) -> Self {
        let mut inv = Self::default();
        inv.decide(a.as_slice(), a.nrows(), tolerance);
        inv
    }

    /// [`TaskInverse::new`] in place for the m×m matrix stored column-major in `a`. Only
    /// an ill-conditioned A (the eigen-decomposition) allocates.
    pub fn decide(&mut self, a: &[f64], m: usize, tolerance: f64) {
        if self.decide_from_lower(a, m, tolerance) {
            return;
        }
        self.eigen(a, m, tolerance);
    }

    /// The decision of [`TaskInverse::decide`] when it needs only the diagonal and the
    /// lower triangle of A (a well-conditioned A is factored, a zero A gets a zero A⁺); false
    /// when A is ill conditioned and its eigen-decomposition, which reads the whole matrix,
    /// is still to be taken ([`TaskInverse::decide`] on the whole matrix).
    pub fn decide_from_lower(&mut self, a: &[f64], m: usize, tolerance: f64) -> bool {
        self.m = m;
        self.factored = false;
        let diag_max = (0..m).map(|i| a[i * m + i]).fold(0.0_f64, f64::max);
        if !(diag_max > 0.0) || !diag_max.is_finite() {
            self.pinv.clear();
            self.pinv.resize(m * m, 0.0);
            return true;
        }
        if self.chol.factor_slice(a, m) && self.chol.min_pivot() > tolerance.sqrt() * diag_max {
            self.factored = true;
            return true;
        }
        false
    }

    /// A⁺ from the eigen-decomposition of A (m×m, column-major in `a`).
    fn eigen(&mut self, a: &[f64], m: usize, tolerance: f64) {
        let a = DMatrix::from_column_slice(m, m, a);
        let pinv = symmetric_pinv_eigen(&a, tolerance);
        self.pinv.clear();
        self.pinv.extend_from_slice(pinv.as_slice());
    }

    /// Whether A⁺ comes from the eigen-decomposition (A ill conditioned, not zero).
    pub fn is_pseudo_inverse(&self) -> bool {
        !self.factored && self.pinv.iter().any(|&x| x != 0.0)
    }

    /// A⁺ v.
    pub fn apply(&self, v: &DVector<f64>) -> DVector<f64> {
        let mut out = DVector::zeros(v.len());
        self.apply_to(v.as_slice(), out.as_mut_slice());
        out
    }

    /// out = A⁺ v.
    pub fn apply_to(&self, v: &[f64], out: &mut [f64]) {
        if self.factored {
            out.copy_from_slice(v);
            self.chol.solve_in_place(out);
        } else {
            let pinv = DMatrixView::from_slice(&self.pinv, self.m, self.m);
            pinv.mul_to(
                &DVectorView::from_slice(v, self.m),
                &mut DVectorViewMut::from_slice(out, self.m),
            );
        }
    }

    /// A⁺ as a matrix.
    pub fn matrix(&self) -> DMatrix<f64> {
        if self.factored {
            self.chol.inverse()
        } else {
            DMatrix::from_column_slice(self.m, self.m, &self.pinv)
        }
    }
}

/// A task's projector in factored form: `N τ = τ − Jᵀ A⁺ J M⁻¹ τ` with `A = J M⁻¹ Jᵀ`.
///
/// Its buffers are reused when it is refilled ([`Projector::start`], then the rows and
/// columns, then [`Projector::finish`]).
#[derive(Debug, Clone, Default)]
pub struct Projector {
    dof: usize,
    rows: usize,
    /// J (rows×N), column-major.
    jac: Vec<f64>,
    /// M⁻¹ Jᵀ (N×rows), column-major: column r is M⁻¹ of row r.
    minv_jt: Vec<f64>,
    /// A = J M⁻¹ Jᵀ (rows×rows), column-major.
    a: Vec<f64>,
    /// A⁺.
    a_pinv: TaskInverse,
    /// J M⁻¹ τ of the last [`Projector::apply_into`].
    task_acc: Vec<f64>,
    /// λ = A⁺ J M⁻¹ τ of the last [`Projector::apply_into`].
    lambda: Vec<f64>,
}

impl Projector {
    /// The projector of an empty task: the identity.
    pub fn identity(dof: usize) -> Self {
        let mut p = Self::default();
        p.start(dof, 0);
        p
    }

    /// The projector of task Jacobian `jac` (m×N).
    pub fn new(jac: DMatrix<f64>, inertia: &Inertia, tolerance: f64) -> Self {
        let mut p = Self::default();
        p.start(jac.ncols(), jac.nrows());
        p.jac.copy_from_slice(jac.as_slice());
        p.minv_jt.copy_from_slice(jac.transpose().as_slice());
        inertia.solve_columns_in_place(&mut p.minv_jt);
        p.finish(tolerance);
        p
    }

    /// The projector of `jac` given M⁻¹ Jᵀ already computed.
    pub fn from_parts(jac: DMatrix<f64>, minv_jt: DMatrix<f64>, tolerance: f64) -> Self {
        let mut p = Self::default();
        p.start(jac.ncols(), jac.nrows());
        p.jac.copy_from_slice(jac.as_slice());
        p.minv_jt.copy_from_slice(minv_jt.as_slice());
        p.finish(tolerance);
        p
    }

    /// Makes room for tasks of up to `rows` rows on `dof` joints (only an ill-conditioned
    /// task inertia then allocates, in its eigen-decomposition).
    pub fn reserve(&mut self, dof: usize, rows: usize) {
        reserve_to(&mut self.jac, rows * dof);
        reserve_to(&mut self.minv_jt, rows * dof);
        reserve_to(&mut self.a, rows * rows);
        reserve_to(&mut self.task_acc, rows);
        reserve_to(&mut self.lambda, rows);
        self.a_pinv.chol.reserve(rows);
        reserve_to(&mut self.a_pinv.pinv, rows * rows);
    }

    /// Starts refilling the projector for a task of `rows` rows on `dof` joints: set every
    /// row with [`Projector::set_row`], then call
    /// [`Projector::finish`].
    pub fn start(&mut self, dof: usize, rows: usize) {
        self.dof = dof;
        self.rows = rows;
        self.jac.resize(rows * dof, 0.0);
        self.minv_jt.resize(dof * rows, 0.0);
        self.a.resize(rows * rows, 0.0);
        self.task_acc.resize(rows, 0.0);
        self.lambda.resize(rows, 0.0);
    }

    /// Row `r` of J and its M⁻¹ Jᵀ column.
    pub fn set_row(&mut self, r: usize, row: &[f64], minv_row: &[f64]) {
        let (rows, dof) = (self.rows, self.dof);
        for (c, &x) in row.iter().enumerate() {
            self.jac[c * rows + r] = x;
        }
        self.minv_jt[r * dof..(r + 1) * dof].copy_from_slice(minv_row);
    }

    /// Row `r` of J is the unit row of joint `joint` (a joint-space task): M⁻¹ Jᵀ is then
    /// a column of M⁻¹.
    pub fn set_unit_row(&mut self, r: usize, joint: usize, inertia: &Inertia) {
        let (rows, dof) = (self.rows, self.dof);
        for c in 0..dof {
            self.jac[c * rows + r] = if c == joint { 1.0 } else { 0.0 };
        }
        let col = &mut self.minv_jt[r * dof..(r + 1) * dof];
        col.fill(0.0);
        col[joint] = 1.0;
        inertia.solve_in_place(col);
    }

    /// Computes A = J M⁻¹ Jᵀ and decides how to invert it.
    pub fn finish(&mut self, tolerance: f64) {
        if self.rows == 0 {
            return;
        }
        let (m, n) = (self.rows, self.dof);
        // A well-conditioned A needs only its lower triangle; the eigen-decomposition of an
        // ill-conditioned one gets the whole product.
        matmul::mul_lower_to(&self.jac, &self.minv_jt, &mut self.a, m, n);
        if !self.a_pinv.decide_from_lower(&self.a, m, tolerance) {
            matmul::mul_to(&self.jac, &self.minv_jt, &mut self.a, m, n, m);
            self.a_pinv.decide(&self.a, m, tolerance);
        }
    }

    /// Number of task rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    fn jac_view(&self) -> DMatrixView<'_, f64> {
        DMatrixView::from_slice(&self.jac, self.rows, self.dof)
    }

    fn minv_jt_view(&self) -> DMatrixView<'_, f64> {
        DMatrixView::from_slice(&self.minv_jt, self.dof, self.rows)
    }

    /// N τ = τ − Jᵀ (A⁺ (J M⁻¹ τ)); J M⁻¹ τ = (M⁻¹ Jᵀ)ᵀ τ since M is symmetric.
    pub fn apply(&self, tau: &DVector<f64>) -> DVector<f64> {
        self.apply_with_lambda(tau).0
    }

    /// N τ and the task force λ = A⁺ J M⁻¹ τ removed from it (N τ = τ − Jᵀ λ).
    pub fn apply_with_lambda(&self, tau: &DVector<f64>) -> (DVector<f64>, DVector<f64>) {
        let mut p = self.clone();
        let mut out = DVector::zeros(tau.len());
        p.apply_into(tau.as_slice(), out.as_mut_slice());
        (out, DVector::from_column_slice(&p.lambda))
    }

    /// out = N τ; keeps λ for [`Projector::acceleration_into`].
    pub fn apply_into(&mut self, tau: &[f64], out: &mut [f64]) {
        if self.rows == 0 {
            out.copy_from_slice(tau);
            return;
        }
        // (M⁻¹ Jᵀ)ᵀ τ and τ − Jᵀ λ column by column, with nalgebra's dot products.
        let (dof, rows) = (self.dof, self.rows);
        for (t, col) in self.task_acc.iter_mut().zip(self.minv_jt.chunks_exact(dof)) {
            *t = nalgebra_dot(col, tau);
        }
        self.a_pinv.apply_to(&self.task_acc, &mut self.lambda);
        for ((o, t), col) in out.iter_mut().zip(tau).zip(self.jac.chunks_exact(rows)) {
            *o = t - nalgebra_dot(col, &self.lambda);
        }
    }

    /// M⁻¹ Jᵀ λ, the joint acceleration a task force λ causes.
    pub fn acceleration_of(&self, lambda: &DVector<f64>) -> DVector<f64> {
        let mut out = DVector::zeros(self.dof);
        self.acceleration_to(lambda.as_slice(), out.as_mut_slice());
        out
    }

    /// out = M⁻¹ Jᵀ λ for the λ of the last [`Projector::apply_into`].
    pub fn acceleration_into(&self, out: &mut [f64]) {
        self.acceleration_to(&self.lambda, out);
    }

    fn acceleration_to(&self, lambda: &[f64], out: &mut [f64]) {
        if self.rows == 0 {
            out.fill(0.0);
            return;
        }
        self.minv_jt_view().mul_to(
            &DVectorView::from_slice(lambda, self.rows),
            &mut DVectorViewMut::from_slice(out, self.dof),
        );
    }

    /// The full N×N matrix N = I − Jᵀ A⁺ J M⁻¹ (for logging and verification).
    pub fn matrix(&self) -> DMatrix<f64> {
        let n = self.dof;
        if self.rows() == 0 {
            return DMatrix::identity(n, n);
        }
        let jbar_t = self.a_pinv.matrix() * self.minv_jt_view().transpose();
        DMatrix::identity(n, n) - self.jac_view().tr_mul(&jbar_t)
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

/// The buffers and results of Algorithm 1 ([`contact_projection`]), reused from step to
/// step.
#[derive(Debug, Clone, Default)]
pub struct ProjectionWorkspace {
    /// Indices (into the list of undesired contacts) whose rows were added to J_τ0.
    pub blocking: Vec<usize>,
    /// The desired rows, τ_0 and the undesired rows, one column after the other, each
    /// replaced by W⁻¹ of it (M = W Wᵀ, see [`Inertia::half_solve_columns_in_place`]), when
    /// they do not fit in `lanes`.
    solved: Vec<f64>,
    /// The same half-solved columns as the lanes of N rows, when there are at most
    /// [`LANES`] of them and N ≤ [`LANE_DIM`] (then `solved` is not used).
    lanes: Vec<[f64; LANES]>,
    /// Their Gram matrix (column-major): entry (r, s) is `x_r M⁻¹ x_s` for the columns r, s.
    gram: Vec<f64>,
    /// The columns of J_τ0's rows (into `solved` and `gram`).
    task: Vec<usize>,
    /// A = J_τ0 M⁻¹ J_τ0ᵀ (column-major).
    a: Vec<f64>,
    /// A⁺.
    a_pinv: TaskInverse,
    /// J_τ0 M⁻¹ τ_0.
    task_acc: Vec<f64>,
    /// λ = A⁺ J_τ0 M⁻¹ τ_0, so that N_τ0 τ_0 = τ_0 − J_τ0ᵀ λ.
    lambda: Vec<f64>,
    /// W⁻¹ N_τ0 τ_0, then M⁻¹ N_τ0 τ_0.
    minv_proj: Vec<f64>,
    /// Undesired rows' J M⁻¹ N_τ0 τ_0.
    pushes: Vec<f64>,
    /// Undesired rows found pushed in the last iteration.
    newly: Vec<usize>,
    /// Whether the last projection's half-solved columns are in `lanes` (else `solved`).
    in_lanes: bool,
    /// Leave an ill-conditioned task's λ unrefined, as the controller of earlier versions
    /// did ([`super::LimitLevel::TopPriority`]; set by the controller every step; default
    /// false: refine).
    pub skip_refinement: bool,
    /// W⁻¹ N_τ0 τ_0, for the refinement of an ill-conditioned task.
    refine: Vec<f64>,
    /// J_τ0 M⁻¹ N_τ0 τ_0 computed from it, and A⁺ of that (the correction of λ).
    residual: Vec<f64>,
    correction: Vec<f64>,
}

impl ProjectionWorkspace {
    /// Makes room for up to `rows` contact rows on `dof` joints (only an ill-conditioned
    /// task inertia then allocates, in its eigen-decomposition).
    pub fn reserve(&mut self, dof: usize, rows: usize) {
        reserve_to(&mut self.blocking, rows);
        reserve_to(&mut self.solved, (rows + 1) * dof);
        reserve_to(&mut self.lanes, dof);
        reserve_to(&mut self.gram, (rows + 1) * (rows + 1));
        reserve_to(&mut self.task, rows);
        reserve_to(&mut self.a, rows * rows);
        self.a_pinv.chol.reserve(rows);
        reserve_to(&mut self.a_pinv.pinv, rows * rows);
        reserve_to(&mut self.task_acc, rows);
        reserve_to(&mut self.lambda, rows);
        reserve_to(&mut self.minv_proj, dof);
        reserve_to(&mut self.pushes, rows);
        reserve_to(&mut self.newly, rows);
        reserve_to(&mut self.refine, dof);
        reserve_to(&mut self.residual, rows);
        reserve_to(&mut self.correction, rows);
    }

    /// Column `col` of the last projection's half-solved columns (W⁻¹ of a desired row,
    /// τ_0 or an undesired row, in [`contact_projection`]'s order) into `out` (N entries).
    fn half_solved_into(&self, col: usize, out: &mut [f64]) {
        if self.in_lanes {
            for (o, row) in out.iter_mut().zip(&self.lanes) {
                *o = row[col];
            }
        } else {
            let dof = out.len();
            out.copy_from_slice(&self.solved[col * dof..(col + 1) * dof]);
        }
    }
}

/// Algorithm 1. `desired_rows` are the contact Jacobians nᵢᵀJⁱ of C∩D (one row each),
/// `undesired_rows` those of C\D. An undesired row joins J_τ0 when the torques would
/// accelerate its contact point into the surface (`Jⁱ M⁻¹ τ > 0`). With `iterate`, the test
/// is repeated on the projected torques until none is pushed, which makes Eq. 9 hold for
/// the torques actually applied.
///
/// Every product `a M⁻¹ b` it needs is a dot product of half-solved vectors
/// (`(W⁻¹ a) · (W⁻¹ b)`, M = W Wᵀ): one half solve of the desired rows, τ_0 and the
/// undesired rows, then their Gram matrix, gives the task inertias J_τ0 M⁻¹ J_τ0ᵀ, the task
/// accelerations J_τ0 M⁻¹ τ_0 and every undesired row's test, for every iteration. Only the
/// slack of the iterated test needs M⁻¹ N_τ0 τ_0 itself, and only when a row may be pushed.
///
/// N_τ0 τ_0 goes to `projected` (N entries); the blocking rows and λ stay in `ws`.
#[allow(clippy::too_many_arguments)]
pub fn contact_projection(
    desired_rows: &[DVector<f64>],
    undesired_rows: &[DVector<f64>],
    tau0: &DVector<f64>,
    inertia: &Inertia,
    tolerance: f64,
    iterate: bool,
    ws: &mut ProjectionWorkspace,
    projected: &mut DVector<f64>,
) {
    ws.blocking.clear();
    project_keeping(
        desired_rows,
        undesired_rows,
        tau0.as_slice(),
        inertia,
        tolerance,
        iterate,
        ws,
        projected.as_mut_slice(),
    );
}

/// [`contact_projection`] that starts from the blocking rows already in `ws.blocking`
/// (sorted, each once) instead of none: J_τ0 gets those rows, the rows `tau0` pushes and,
/// with `iterate`, the rows the projected torque pushes.
#[allow(clippy::too_many_arguments)]
fn project_keeping(
    desired_rows: &[DVector<f64>],
    undesired_rows: &[DVector<f64>],
    tau0: &[f64],
    inertia: &Inertia,
    tolerance: f64,
    iterate: bool,
    ws: &mut ProjectionWorkspace,
    projected: &mut [f64],
) {
    let dof = tau0.len();
    let (nd, nu) = (desired_rows.len(), undesired_rows.len());
    // Columns: the desired rows 0..nd, τ_0 at nd, the undesired rows after it.
    let t0 = nd;
    let k = nd + 1 + nu;
    let columns = desired_rows
        .iter()
        .map(|r| r.as_slice())
        .chain(std::iter::once(tau0))
        .chain(undesired_rows.iter().map(|r| r.as_slice()));
    ws.gram.resize(k * k, 0.0);
    // Few enough columns are gathered as lanes once, half-solved and multiplied there;
    // more are solved and multiplied [`LANES`] at a time from `solved`. Both give the
    // same bits.
    let in_lanes = k <= LANES && dof <= LANE_DIM;
    ws.in_lanes = in_lanes;
    if in_lanes {
        ws.lanes.clear();
        ws.lanes.resize(dof, [0.0; LANES]);
        for (l, c) in columns.enumerate() {
            for (row, &v) in ws.lanes.iter_mut().zip(c) {
                row[l] = v;
            }
        }
        inertia.half_solve_lanes_in_place(&mut ws.lanes);
        linalg::gram_of_lanes(&ws.lanes, k, &mut ws.gram);
    } else {
        ws.solved.clear();
        for c in columns {
            ws.solved.extend_from_slice(c);
        }
        inertia.half_solve_columns_in_place(&mut ws.solved);
        linalg::gram_into(&ws.solved, dof, &mut ws.gram);
    }
    let gram = &ws.gram;
    let g = |r: usize, s: usize| gram[s * k + r];
    let undesired_col = |i: usize| nd + 1 + i;
    let blocking = &mut ws.blocking;
    if blocking.is_empty() {
        blocking.extend((0..nu).filter(|&i| g(undesired_col(i), t0) > 0.0));
    } else {
        let kept = blocking.len();
        for i in 0..nu {
            if g(undesired_col(i), t0) > 0.0 && !blocking[..kept].contains(&i) {
                blocking.push(i);
            }
        }
        blocking.sort_unstable();
    }
    loop {
        ws.task.clear();
        ws.task.extend(0..nd);
        ws.task.extend(blocking.iter().map(|&i| undesired_col(i)));
        let m = ws.task.len();
        ws.lambda.clear();
        ws.lambda.resize(m, 0.0);
        if m > 0 {
            ws.a.resize(m * m, 0.0);
            for (col, &s) in ws.a.chunks_exact_mut(m).zip(&ws.task) {
                let gram_col = &gram[s * k..(s + 1) * k];
                for (x, &r) in col.iter_mut().zip(&ws.task) {
                    *x = gram_col[r];
                }
            }
            ws.task_acc.resize(m, 0.0);
            let gram_t0 = &gram[t0 * k..(t0 + 1) * k];
            for (x, &r) in ws.task_acc.iter_mut().zip(&ws.task) {
                *x = gram_t0[r];
            }
            ws.a_pinv.decide(&ws.a, m, tolerance);
            ws.a_pinv.apply_to(&ws.task_acc, &mut ws.lambda);
        }
        // N_τ0 τ_0 = τ_0 − J_τ0ᵀ λ.
        let out = &mut *projected;
        out.copy_from_slice(tau0);
        let rows = desired_rows
            .iter()
            .chain(blocking.iter().map(|&i| &undesired_rows[i]));
        for (row, &l) in rows.zip(&ws.lambda) {
            for (o, x) in out.iter_mut().zip(row.as_slice()) {
                *o -= x * l;
            }
        }
        if m > 0 && !ws.skip_refinement && ws.a_pinv.is_pseudo_inverse() {
            // An ill-conditioned A (nearly parallel rows): λ from the eigen-decomposition
            // carries its round-off, about ε λ_max / λ_min of the task acceleration. One step
            // of iterative refinement on J_τ0 M⁻¹ N_τ0 τ_0, computed afresh from the
            // projected torque, removes it along the kept directions (A⁺ drops the others).
            ws.refine.clear();
            ws.refine.extend_from_slice(out);
            inertia.half_solve_columns_in_place(&mut ws.refine);
            ws.residual.clear();
            for &c in &ws.task {
                let r = if in_lanes {
                    ws.lanes
                        .iter()
                        .zip(&ws.refine)
                        .map(|(row, h)| row[c] * h)
                        .sum()
                } else {
                    nalgebra_dot(&ws.solved[c * dof..(c + 1) * dof], &ws.refine)
                };
                ws.residual.push(r);
            }
            ws.correction.clear();
            ws.correction.resize(m, 0.0);
            ws.a_pinv.apply_to(&ws.residual, &mut ws.correction);
            let rows = desired_rows
                .iter()
                .chain(blocking.iter().map(|&i| &undesired_rows[i]));
            for ((row, &d), l) in rows.zip(&ws.correction).zip(ws.lambda.iter_mut()) {
                *l += d;
                for (o, x) in out.iter_mut().zip(row.as_slice()) {
                    *o -= x * d;
                }
            }
        }
        if !iterate {
            return;
        }
        // Each other undesired row's J M⁻¹ N_τ0 τ_0 = J M⁻¹ τ_0 − Σ_r (J M⁻¹ J_rᵀ) λ_r.
        ws.pushes.clear();
        ws.pushes.extend((0..nu).map(|i| {
            let c = undesired_col(i);
            let along: f64 = ws
                .task
                .iter()
                .zip(&ws.lambda)
                .map(|(&r, l)| g(c, r) * l)
                .sum();
            g(c, t0) - along
        }));
        let candidate = |i: usize| !blocking.contains(&i) && ws.pushes[i] > 0.0;
        if !(0..nu).any(candidate) {
            return;
        }
        // A small positive slack keeps round-off from re-adding rows forever: relative to
        // M⁻¹ N_τ0 τ_0 = W⁻ᵀ (W⁻¹ τ_0 − Σ_r W⁻¹ J_rᵀ λ_r).
        ws.minv_proj.clear();
        if in_lanes {
            ws.minv_proj.extend(ws.lanes.iter().map(|row| row[t0]));
            for (&r, &l) in ws.task.iter().zip(&ws.lambda) {
                for (x, row) in ws.minv_proj.iter_mut().zip(&ws.lanes) {
                    *x -= row[r] * l;
                }
            }
        } else {
            ws.minv_proj
                .extend_from_slice(&ws.solved[t0 * dof..(t0 + 1) * dof]);
            for (&r, &l) in ws.task.iter().zip(&ws.lambda) {
                let col = &ws.solved[r * dof..(r + 1) * dof];
                for (x, y) in ws.minv_proj.iter_mut().zip(col) {
                    *x -= y * l;
                }
            }
        }
        inertia.half_solve_t_in_place(&mut ws.minv_proj);
        let minv_proj = DVectorView::from_slice(&ws.minv_proj, dof);
        let scale = minv_proj.amax().max(f64::MIN_POSITIVE);
        ws.newly.clear();
        ws.newly.extend(
            (0..nu)
                .filter(|&i| candidate(i))
                .filter(|&i| ws.pushes[i] > 1e-12 * scale * undesired_rows[i].amax()),
        );
        if ws.newly.is_empty() {
            return;
        }
        blocking.extend_from_slice(&ws.newly);
        blocking.sort_unstable();
    }
}

/// The buffers of [`held_joint_projection`], reused from step to step.
#[derive(Debug, Clone, Default)]
pub struct HeldJointWorkspace {
    /// W⁻¹ e_k for the held joints k, one column after the other.
    unit: Vec<f64>,
    /// W⁻¹ N_C e_k (N_C the projector of J_τ0), likewise.
    projected_unit: Vec<f64>,
    /// W⁻¹ of the rows of J_τ0, one after the other.
    rows: Vec<f64>,
    /// W⁻¹ N_C τ for the torque τ of the last projection.
    projected: Vec<f64>,
    /// J_τ0 M⁻¹ e_k, then A⁺ of it.
    task_acc: Vec<f64>,
    nu: Vec<f64>,
    /// S = E M⁻¹ N_C Eᵀ (column-major), E the unit rows of the held joints.
    s: Vec<f64>,
    /// S⁺.
    s_pinv: TaskInverse,
    /// S f − E M⁻¹ N_C τ.
    rhs: Vec<f64>,
    /// S⁺ of it, the step of h.
    delta: Vec<f64>,
    /// The held joints' torques h (τ_limits = Eᵀ h).
    h: Vec<f64>,
}

impl HeldJointWorkspace {
    /// Makes room for up to `dof` held joints and `rows` contact rows on `dof` joints (only
    /// an ill-conditioned S then allocates, in its eigen-decomposition).
    pub fn reserve(&mut self, dof: usize, rows: usize) {
        reserve_to(&mut self.unit, dof * dof);
        reserve_to(&mut self.projected_unit, dof * dof);
        reserve_to(&mut self.rows, rows * dof);
        reserve_to(&mut self.projected, dof);
        reserve_to(&mut self.task_acc, rows);
        reserve_to(&mut self.nu, rows);
        reserve_to(&mut self.s, dof * dof);
        self.s_pinv.chol.reserve(dof);
        reserve_to(&mut self.s_pinv.pinv, dof * dof);
        reserve_to(&mut self.rhs, dof);
        reserve_to(&mut self.delta, dof);
        reserve_to(&mut self.h, dof);
    }
}

/// The joint-limit level between τ_0 and the contacts: the held joints' torques h, added
/// to τ_0 *before* Algorithm 1's projection, so that the torque sent on is
/// `N_τ0 (τ_0 + Eᵀ h)` and Eqs. 8–9 hold for all of it exactly as without a limit.
///
/// E stacks the unit rows e_kᵀ of the `held` joints, f their limit torques (the PD away
/// from the limit), N_C the projector of J_τ0 and `S = E M⁻¹ N_C Eᵀ` the held joints' task
/// inertia inverse inside the contacts' null space. h solves
///
/// ```text
/// E M⁻¹ N_C (τ_0 + Eᵀ h) = S f
/// ```
///
/// with S⁺: what τ_0 alone would do to the held joints through the projection is removed,
/// and the held joints get the acceleration of f acting through N_C. In Algorithm 2's
/// terms, `N_C (τ_0 + Eᵀ h) = N_C (Eᵀ f + N_{E|C} τ_0)`: the limit task ranks above τ_0
/// and below the contact tasks. A held joint that the contact rows fix (a zero or
/// dropped eigenvalue of S) gets no torque along that direction: the contacts win.
///
/// On entry `ws` holds [`contact_projection`] of `tau0` (the same rows, tolerance and
/// `iterate`). Adding h can make more undesired rows blocking; then h is corrected for
/// the grown J_τ0 and projected again until J_τ0 stays (rows are only added, so at most
/// |C\D| + 1 passes). On return `tau_limits` holds Eᵀ h, `projected_tau` τ_0 + Eᵀ h,
/// `projected` N_τ0 (τ_0 + Eᵀ h), and `ws` that projection.
#[allow(clippy::too_many_arguments)]
pub fn held_joint_projection(
    desired_rows: &[DVector<f64>],
    undesired_rows: &[DVector<f64>],
    tau0: &[f64],
    inertia: &Inertia,
    tolerance: f64,
    iterate: bool,
    held: &[usize],
    f: &[f64],
    ws: &mut ProjectionWorkspace,
    hw: &mut HeldJointWorkspace,
    tau_limits: &mut [f64],
    projected_tau: &mut [f64],
    projected: &mut [f64],
) {
    let dof = tau0.len();
    let e = held.len();
    debug_assert_eq!(f.len(), e);
    let t0 = desired_rows.len();
    hw.unit.clear();
    hw.unit.resize(e * dof, 0.0);
    for (col, &k) in hw.unit.chunks_exact_mut(dof).zip(held) {
        col[k] = 1.0;
    }
    inertia.half_solve_columns_in_place(&mut hw.unit);
    hw.h.clear();
    hw.h.resize(e, 0.0);
    projected_tau.copy_from_slice(tau0);
    loop {
        // The half-solved rows of J_τ0 and W⁻¹ N_C τ = W⁻¹ τ − Σ_r λ_r W⁻¹ J_rᵀ.
        let m = ws.task.len();
        hw.rows.clear();
        hw.rows.resize(m * dof, 0.0);
        for (out, &c) in hw.rows.chunks_exact_mut(dof).zip(&ws.task) {
            ws.half_solved_into(c, out);
        }
        hw.projected.clear();
        hw.projected.resize(dof, 0.0);
        ws.half_solved_into(t0, &mut hw.projected);
        for (row, &l) in hw.rows.chunks_exact(dof).zip(&ws.lambda) {
            for (x, y) in hw.projected.iter_mut().zip(row) {
                *x -= y * l;
            }
        }
        // W⁻¹ N_C e_k = W⁻¹ e_k − Σ_r ν_r W⁻¹ J_rᵀ, ν = A⁺ J_τ0 M⁻¹ e_k.
        hw.projected_unit.clear();
        hw.projected_unit.extend_from_slice(&hw.unit);
        if m > 0 {
            hw.task_acc.resize(m, 0.0);
            hw.nu.resize(m, 0.0);
            for (unit, out) in hw
                .unit
                .chunks_exact(dof)
                .zip(hw.projected_unit.chunks_exact_mut(dof))
            {
                for (a, row) in hw.task_acc.iter_mut().zip(hw.rows.chunks_exact(dof)) {
                    *a = nalgebra_dot(unit, row);
                }
                ws.a_pinv.apply_to(&hw.task_acc, &mut hw.nu);
                for (row, &l) in hw.rows.chunks_exact(dof).zip(&hw.nu) {
                    for (x, y) in out.iter_mut().zip(row) {
                        *x -= y * l;
                    }
                }
            }
        }
        // S (j, k) = e_jᵀ M⁻¹ N_C e_k, and S f − E M⁻¹ N_C τ.
        hw.s.clear();
        for pk in hw.projected_unit.chunks_exact(dof) {
            for uj in hw.unit.chunks_exact(dof) {
                hw.s.push(nalgebra_dot(uj, pk));
            }
        }
        hw.rhs.clear();
        for (j, uj) in hw.unit.chunks_exact(dof).enumerate() {
            let sf: f64 = (0..e).map(|k| hw.s[k * e + j] * f[k]).sum();
            hw.rhs.push(sf - nalgebra_dot(uj, &hw.projected));
        }
        hw.s_pinv.decide(&hw.s, e, tolerance);
        hw.delta.clear();
        hw.delta.resize(e, 0.0);
        hw.s_pinv.apply_to(&hw.rhs, &mut hw.delta);
        for ((h, d), &k) in hw.h.iter_mut().zip(&hw.delta).zip(held) {
            *h += d;
            projected_tau[k] = tau0[k] + *h;
        }
        let before = ws.blocking.len();
        project_keeping(
            desired_rows,
            undesired_rows,
            projected_tau,
            inertia,
            tolerance,
            iterate,
            ws,
            projected,
        );
        if ws.blocking.len() == before {
            break;
        }
    }
    tau_limits.fill(0.0);
    for (&h, &k) in hw.h.iter().zip(held) {
        tau_limits[k] = h;
    }
}
