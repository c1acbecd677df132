//! A small dense Cholesky factorisation for the controller's symmetric positive definite
//! systems (the 23×23 inertia, the m×m task inertias). At these sizes plain loops over
//! contiguous rows beat the generic solvers by a wide margin.
use nalgebra::{DMatrix, DVector};

/// Cholesky factor L of a symmetric positive definite matrix A = L Lᵀ, stored twice
/// (L and Lᵀ, both row-major) so that both triangular solves run over contiguous memory.
///
/// [`Chol::factor`] refactorises in place: the controller keeps one factor per system and
/// reuses its buffers from step to step.
#[derive(Debug, Clone, Default)]
pub struct Chol {
    n: usize,
    /// L row-major: row i holds L[i][0..=i] at i·n.
    l: Vec<f64>,
    /// Lᵀ row-major, i.e. L column-major: row i holds L[i..n][i] at i·n + i. The
    /// factorisation runs in this buffer; the other triangle holds leftovers of A.
    lt: Vec<f64>,
    /// 1 / L[i][i]: the solves multiply instead of dividing on their dependency chain.
    inv_diag: Vec<f64>,
}

/// Dot product with four independent accumulators: a single running sum is bound by the
/// floating-point add latency, which dominated the triangular solves.
#[inline(always)]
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
        let mut chol = Self::default();
        chol.factor(a).then_some(chol)
    }

    /// Makes room for factors up to n×n, so that refactorising allocates nothing.
    pub fn reserve(&mut self, n: usize) {
        reserve_to(&mut self.l, n * n);
        reserve_to(&mut self.lt, n * n);
        reserve_to(&mut self.inv_diag, n);
    }

    /// Factorises the lower triangle of `a` into `self`, reusing its buffers; false when a
    /// pivot is not positive or finite (then `self` holds no usable factor).
    pub fn factor(&mut self, a: &DMatrix<f64>) -> bool {
        debug_assert_eq!(a.nrows(), a.ncols());
        self.factor_slice(a.as_slice(), a.nrows())
    }

    /// [`Chol::factor`] of the n×n matrix stored column-major in `a`.
    ///
    /// Right-looking (outer-product) form on a column-major copy: every update is an axpy
    /// over a contiguous column, which the compiler vectorises.
    pub fn factor_slice(&mut self, a: &[f64], n: usize) -> bool {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY (both): the processor supports AVX2 (checked just above).
            if n <= SMALL {
                return unsafe { self.factor_small_avx2(a, n) };
            }
            return unsafe { self.factor_avx2(a, n) };
        }
        self.factor_portable(a, n)
    }

    /// [`Chol::factor_slice`] for n ≤ [`SMALL`] (the task inertias) with AVX2 intrinsics:
    /// the columns in a stack buffer of three registers each, the same left-looking
    /// subtractions per entry as [`Chol::factor_portable`] in the same order (no fused
    /// multiply-add), so bit-identical results. A column's updates and its scaling cover
    /// whole registers: the entries above the diagonal they reach are never read.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn factor_small_avx2(&mut self, a: &[f64], n: usize) -> bool {
        use std::arch::x86_64::{_mm256_mul_pd, _mm256_set1_pd, _mm256_setzero_pd, _mm256_sub_pd};
        debug_assert!(n <= SMALL && a.len() == n * n);
        self.n = n;
        self.l.resize(n * n, 0.0);
        self.lt.resize(n * n, 0.0);
        self.inv_diag.resize(n, 0.0);
        let mut w = [SmallColumn {
            v: [_mm256_setzero_pd(); SMALL / 4],
        }; SMALL];
        let regs = n.div_ceil(4);
        for (j, col) in w.iter_mut().enumerate().take(n) {
            // SAFETY: every bit pattern is a valid f64.
            let s = unsafe { &mut col.s };
            for (x, &v) in s[j..n].iter_mut().zip(&a[j * n + j..(j + 1) * n]) {
                *x = v;
            }
        }
        for j in 0..n {
            let first = j / 4;
            // SAFETY (the unions' reads): every bit pattern is a valid f64 and `__m256d`.
            let mut acc = unsafe { w[j].v };
            for col in &w[..j] {
                let f = unsafe { col.s[j] };
                // The portable factor skips the columns with L[j][k] = 0 too.
                if f != 0.0 {
                    let f = _mm256_set1_pd(f);
                    let v = unsafe { &col.v };
                    for r in first..regs {
                        acc[r] = _mm256_sub_pd(acc[r], _mm256_mul_pd(v[r], f));
                    }
                }
            }
            let d = unsafe { SmallColumn { v: acc }.s[j] };
            if !(d > 0.0) || !d.is_finite() {
                return false;
            }
            let d = d.sqrt();
            let inv = 1.0 / d;
            self.inv_diag[j] = inv;
            let scale = _mm256_set1_pd(inv);
            for x in &mut acc[first..regs] {
                *x = _mm256_mul_pd(*x, scale);
            }
            w[j].v = acc;
            unsafe { w[j].s[j] = d };
        }
        // L[j..n][j] into both copies.
        for (j, col) in w.iter().enumerate().take(n) {
            let s = unsafe { &col.s };
            // Indexed: the iterator forms compile to about 15% more instructions here.
            #[allow(clippy::needless_range_loop)]
            for r in j..n {
                self.lt[j * n + r] = s[r];
                self.l[r * n + j] = s[r];
            }
        }
        true
    }

    /// [`Chol::factor_slice`] compiled for AVX2: wider registers, the same operations in the
    /// same order (no fused multiply-add), so bit-identical results.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn factor_avx2(&mut self, a: &[f64], n: usize) -> bool {
        self.factor_portable(a, n)
    }

    #[inline(always)]
    fn factor_portable(&mut self, a: &[f64], n: usize) -> bool {
        debug_assert_eq!(a.len(), n * n);
        self.n = n;
        // Only the triangles are read: stale entries elsewhere are harmless.
        self.l.resize(n * n, 0.0);
        self.inv_diag.resize(n, 0.0);
        // Column-major working copy; after step j, column j holds L[j..n][j].
        //
        // Left-looking: column j receives A[j..n][j] -= L[j..n][k] · L[j][k] from every
        // finished column k < j with L[j][k] ≠ 0, in increasing k: per entry the same
        // subtractions in the same order as the right-looking (outer-product) form, but up
        // to four columns k in one pass over column j.
        let w = &mut self.lt;
        w.clear();
        w.extend_from_slice(a);
        for j in 0..n {
            let (done, rest) = w.split_at_mut(j * n);
            let col_j = &mut rest[j..n];
            let mut group = [0usize; 4];
            let mut g = 0;
            for k in 0..j {
                if done[k * n + j] != 0.0 {
                    group[g] = k;
                    g += 1;
                    if g == 4 {
                        subtract_columns(col_j, done, &group, j, n);
                        g = 0;
                    }
                }
            }
            match g {
                1 => subtract_columns(col_j, done, &[group[0]], j, n),
                2 => subtract_columns(col_j, done, &[group[0], group[1]], j, n),
                3 => subtract_columns(col_j, done, &[group[0], group[1], group[2]], j, n),
                _ => {}
            }
            let d = col_j[0];
            if !(d > 0.0) || !d.is_finite() {
                return false;
            }
            let d = d.sqrt();
            let inv = 1.0 / d;
            self.inv_diag[j] = inv;
            col_j[0] = d;
            for x in &mut col_j[1..] {
                *x *= inv;
            }
        }
        // L row-major from L column-major (which stays in `lt`): column j's entries L[j..n][j]
        // go down column j of the row-major copy, n apart.
        for (j, col) in self.lt.chunks_exact(n).enumerate() {
            for (dst, &v) in self.l[j * n + j..].iter_mut().step_by(n).zip(&col[j..]) {
                *dst = v;
            }
        }
        true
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
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above).
            return unsafe { self.solve_avx2(b) };
        }
        self.solve_portable(b)
    }

    /// [`Chol::solve_in_place`] compiled for AVX2 (same operations, see
    /// [`Chol::factor_avx2`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn solve_avx2(&self, b: &mut [f64]) {
        self.solve_portable(b)
    }

    #[inline(always)]
    fn solve_portable(&self, b: &mut [f64]) {
        self.forward_portable(b);
        self.backward_portable(b);
    }

    /// L y = b.
    #[inline(always)]
    fn forward_portable(&self, b: &mut [f64]) {
        let n = self.n;
        for i in 0..n {
            let s = dot(&self.l[i * n..i * n + i], &b[..i]);
            b[i] = (b[i] - s) * self.inv_diag[i];
        }
    }

    /// Lᵀ x = y.
    #[inline(always)]
    fn backward_portable(&self, b: &mut [f64]) {
        let n = self.n;
        for i in (0..n).rev() {
            let s = dot(&self.lt[i * n + i + 1..(i + 1) * n], &b[i + 1..n]);
            b[i] = (b[i] - s) * self.inv_diag[i];
        }
    }

    /// Solves Lᵀ x = b in place (the second half of [`Chol::solve_in_place`]).
    pub fn backward_in_place(&self, b: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above).
            return unsafe { self.backward_avx2(b) };
        }
        self.backward_portable(b)
    }

    /// [`Chol::backward_in_place`] compiled for AVX2 (same operations, see
    /// [`Chol::factor_avx2`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn backward_avx2(&self, b: &mut [f64]) {
        self.backward_portable(b)
    }

    /// A⁻¹ v.
    pub fn solve_vec(&self, v: &DVector<f64>) -> DVector<f64> {
        let mut out = v.clone();
        self.solve_in_place(out.as_mut_slice());
        out
    }

    /// A⁻¹ B for every column of B.
    pub fn solve_columns(&self, mut b: DMatrix<f64>) -> DMatrix<f64> {
        self.solve_columns_in_place(b.as_mut_slice());
        b
    }

    /// A⁻¹ B in place for the columns of B stored one after the other in `data` (n values
    /// each), up to [`LANES`] columns at a time (see [`Chol::solve_selected_in_place`]).
    pub fn solve_columns_in_place(&self, data: &mut [f64]) {
        self.columns_in_place(data, false);
    }

    /// L⁻¹ B in place for the columns of B stored one after the other in `data` (n values
    /// each): the first half of [`Chol::solve_columns_in_place`], so that A⁻¹ = L⁻ᵀ L⁻¹
    /// splits into the two.
    pub fn forward_columns_in_place(&self, data: &mut [f64]) {
        self.columns_in_place(data, true);
    }

    fn columns_in_place(&self, data: &mut [f64], forward_only: bool) {
        let n = self.n;
        if n == 0 {
            return;
        }
        let k = data.len() / n;
        let mut start = 0;
        while start < k {
            let count = (k - start).min(LANES);
            let cols: [usize; LANES] = std::array::from_fn(|l| start + l);
            self.solve_group(data, &cols[..count], forward_only);
            start += count;
        }
    }

    /// A⁻¹ x in place for the columns `cols` of `data` (columns of n values one after the
    /// other; the others are left alone). The arithmetic of each column is that of
    /// [`Chol::solve_in_place`], so the results are bit-identical to solving them one by one.
    pub fn solve_selected_in_place(&self, data: &mut [f64], cols: &[usize]) {
        for group in cols.chunks(LANES) {
            self.solve_group(data, group, false);
        }
    }

    /// Up to [`LANES`] columns solved together: gathered row by row into a stack buffer, one
    /// column per lane, so that every row's dot products with the finished rows are vector
    /// operations across the columns (one register per group of four columns), with the same
    /// operations per column as [`dot`]. Systems larger than [`LANE_DIM`] are solved column
    /// by column.
    fn solve_group(&self, data: &mut [f64], cols: &[usize], forward_only: bool) {
        debug_assert!(cols.len() <= LANES);
        let n = self.n;
        if n > LANE_DIM {
            for &c in cols {
                let col = &mut data[c * n..(c + 1) * n];
                if forward_only {
                    self.forward_portable(col);
                } else {
                    self.solve_in_place(col);
                }
            }
            return;
        }
        with_lanes(n, |x| self.solve_lanes_of(data, cols, forward_only, x));
    }

    /// [`Chol::solve_group`] in the lane buffer `x` (n rows, zeroed).
    #[inline(always)]
    fn solve_lanes_of(
        &self,
        data: &mut [f64],
        cols: &[usize],
        forward_only: bool,
        x: &mut [[f64; LANES]],
    ) {
        let n = self.n;
        for (l, &c) in cols.iter().enumerate() {
            for (row, &v) in x.iter_mut().zip(&data[c * n..(c + 1) * n]) {
                row[l] = v;
            }
        }
        self.lanes_in_place(x, forward_only);
        for (l, &c) in cols.iter().enumerate() {
            for (row, v) in x.iter().zip(&mut data[c * n..(c + 1) * n]) {
                *v = row[l];
            }
        }
    }

    /// L⁻¹ x for every lane of `x` (n ≤ [`LANE_DIM`] rows, one column per lane), each lane
    /// bit-identical to the first half of [`Chol::solve_in_place`] of its column.
    pub fn forward_lanes_in_place(&self, x: &mut [[f64; LANES]]) {
        debug_assert_eq!(x.len(), self.n);
        self.lanes_in_place(x, true);
    }

    /// [`Chol::solve_lanes`], compiled for AVX2 when the processor has it.
    #[inline(always)]
    fn lanes_in_place(&self, x: &mut [[f64; LANES]], forward_only: bool) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above).
            unsafe { self.solve_lanes_avx2(x, forward_only) };
            return;
        }
        self.solve_lanes(x, forward_only);
    }

    /// [`Chol::solve_lanes`] compiled for AVX2 (same operations, see [`Chol::factor_avx2`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn solve_lanes_avx2(&self, x: &mut [[f64; LANES]], forward_only: bool) {
        self.solve_lanes(x, forward_only)
    }

    /// L Lᵀ x = b for every lane of `x` (n rows), or L x = b only.
    #[inline(always)]
    fn solve_lanes(&self, x: &mut [[f64; LANES]], forward_only: bool) {
        let n = self.n;
        for i in 0..n {
            let (done, rest) = x.split_at_mut(i);
            let s = lane_dot(&self.l[i * n..i * n + i], done);
            let inv = self.inv_diag[i];
            for (v, s) in rest[0].iter_mut().zip(s) {
                *v = (*v - s) * inv;
            }
        }
        if forward_only {
            return;
        }
        for i in (0..n).rev() {
            let (head, done) = x.split_at_mut(i + 1);
            let s = lane_dot(&self.lt[i * n + i + 1..(i + 1) * n], done);
            let inv = self.inv_diag[i];
            for (v, s) in head[i].iter_mut().zip(s) {
                *v = (*v - s) * inv;
            }
        }
    }

    /// A⁻¹.
    pub fn inverse(&self) -> DMatrix<f64> {
        self.solve_columns(DMatrix::identity(self.n, self.n))
    }
}

/// Largest system [`Chol::factor_slice`] factorises in registers (the task inertias of up
/// to twelve contact rows).
const SMALL: usize = 12;

/// A column of [`Chol::factor_small_avx2`]: [`SMALL`] values, or three AVX registers.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
#[repr(C)]
union SmallColumn {
    s: [f64; SMALL],
    v: [std::arch::x86_64::__m256d; SMALL / 4],
}

/// Columns of one lane-wise solve ([`Chol::solve_selected_in_place`]): three AVX registers,
/// room for the 11 contact rows and τ_0 of the controller's benchmark in one pass.
pub const LANES: usize = 12;

/// Largest system solved lane-wise (its buffer, `LANE_DIM × LANES` values, is on the stack).
pub const LANE_DIM: usize = 64;

/// Runs `f` on a zeroed lane buffer of `n` ≤ [`LANE_DIM`] rows on the stack, of 24 rows
/// when that is enough (zeroing all [`LANE_DIM`] rows, 6 KB, took as many instructions as
/// the solve of the 23-joint robot's columns).
#[inline(always)]
pub(crate) fn with_lanes<T>(n: usize, f: impl FnOnce(&mut [[f64; LANES]]) -> T) -> T {
    debug_assert!(n <= LANE_DIM);
    if n <= 24 {
        let mut x = [[0.0; LANES]; 24];
        f(&mut x[..n])
    } else {
        let mut x = [[0.0; LANES]; LANE_DIM];
        f(&mut x[..n])
    }
}

/// [`dot`] of `row` with each lane of `x` (as many rows as `row` has entries): per lane the
/// same products, accumulators and sums in the same order.
#[inline(always)]
fn lane_dot(row: &[f64], x: &[[f64; LANES]]) -> [f64; LANES] {
    let mut acc = [[0.0; LANES]; 4];
    let mut rc = row.chunks_exact(4);
    let mut xc = x.chunks_exact(4);
    for (r, xs) in (&mut rc).zip(&mut xc) {
        for q in 0..4 {
            for (a, v) in acc[q].iter_mut().zip(&xs[q]) {
                *a += r[q] * v;
            }
        }
    }
    // `dot`'s tail is an iterator sum: it starts from the sum of nothing.
    let mut tail = [std::iter::empty::<f64>().sum::<f64>(); LANES];
    for (r, xs) in rc.remainder().iter().zip(xc.remainder()) {
        for (t, v) in tail.iter_mut().zip(xs) {
            *t += r * v;
        }
    }
    std::array::from_fn(|l| (acc[0][l] + acc[1][l]) + (acc[2][l] + acc[3][l]) + tail[l])
}

/// The Gram matrix `out = Yᵀ Y` of the k columns of n values stored one after the other in
/// `data` (out k×k, column-major): every entry the four-accumulator [`dot`] of two columns,
/// so that `out` is symmetric bit for bit. Up to [`LANES`] columns of Y are taken at a time
/// as the lanes of a stack buffer (systems larger than [`LANE_DIM`] column by column).
pub fn gram_into(data: &[f64], n: usize, out: &mut [f64]) {
    let k = data.len().checked_div(n).unwrap_or(0);
    debug_assert_eq!(out.len(), k * k);
    if n == 0 {
        out.fill(0.0);
        return;
    }
    if n > LANE_DIM {
        for r in 0..k {
            for s in 0..k {
                out[s * k + r] = dot(&data[r * n..(r + 1) * n], &data[s * n..(s + 1) * n]);
            }
        }
        return;
    }
    for b0 in (0..k).step_by(LANES) {
        with_lanes(n, |x| {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the processor supports AVX2 (checked just above).
                return unsafe { gram_block_avx2(data, n, k, b0, out, x) };
            }
            gram_block(data, n, k, b0, out, x)
        });
    }
}

/// [`gram_block`] compiled for AVX2 (same operations, see [`Chol::factor_avx2`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn gram_block_avx2(
    data: &[f64],
    n: usize,
    k: usize,
    b0: usize,
    out: &mut [f64],
    x: &mut [[f64; LANES]],
) {
    gram_block(data, n, k, b0, out, x)
}

/// The columns b0.. (up to [`LANES`]) of [`gram_into`]'s matrix, in the lane buffer `x`
/// (n rows, zeroed).
#[inline(always)]
fn gram_block(
    data: &[f64],
    n: usize,
    k: usize,
    b0: usize,
    out: &mut [f64],
    x: &mut [[f64; LANES]],
) {
    let w = LANES.min(k - b0);
    for l in 0..w {
        let c = b0 + l;
        for (row, &v) in x.iter_mut().zip(&data[c * n..(c + 1) * n]) {
            row[l] = v;
        }
    }
    for r in 0..k {
        let g = lane_dot(&data[r * n..(r + 1) * n], x);
        for (l, &v) in g[..w].iter().enumerate() {
            out[(b0 + l) * k + r] = v;
        }
    }
}

/// The Gram matrix `out = Yᵀ Y` (k×k, column-major) of the first k ≤ [`LANES`] lanes of
/// `x` (the columns of Y, one per lane, n rows): every entry bit for bit as [`gram_into`]
/// computes it from the columns stored one after the other.
pub fn gram_of_lanes(x: &[[f64; LANES]], k: usize, out: &mut [f64]) {
    debug_assert!(k <= LANES);
    debug_assert_eq!(out.len(), k * k);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor supports AVX2 (checked just above).
        return unsafe { gram_of_lanes_avx2(x, k, out) };
    }
    gram_of_lanes_portable(x, k, out)
}

/// [`gram_of_lanes`] compiled for AVX2 (same operations, see [`Chol::factor_avx2`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn gram_of_lanes_avx2(x: &[[f64; LANES]], k: usize, out: &mut [f64]) {
    gram_of_lanes_portable(x, k, out)
}

#[inline(always)]
fn gram_of_lanes_portable(x: &[[f64; LANES]], k: usize, out: &mut [f64]) {
    // Entry (r, l) for l ≤ r only, in as few registers as reach lane r, then mirrored
    // (the products are the same either way round, so the matrix is symmetric bit for bit).
    for r in 0..k {
        match r / 4 {
            0 => mirror(&lane_dot_lane::<4>(x, r), r, k, out),
            1 => mirror(&lane_dot_lane::<8>(x, r), r, k, out),
            _ => mirror(&lane_dot_lane::<LANES>(x, r), r, k, out),
        }
    }
}

/// Entries (r, l) and (l, r) of the k×k column-major `out` from `g[l]`, for l ≤ r.
#[inline(always)]
fn mirror(g: &[f64], r: usize, k: usize, out: &mut [f64]) {
    for (l, &v) in g[..=r].iter().enumerate() {
        out[l * k + r] = v;
        out[r * k + l] = v;
    }
}

/// [`lane_dot`] of lane `r` of `x` (as the row) with each of the first `W` lanes of `x`:
/// per lane the same products, accumulators and sums in the same order.
#[inline(always)]
fn lane_dot_lane<const W: usize>(x: &[[f64; LANES]], r: usize) -> [f64; W] {
    let mut acc = [[0.0; W]; 4];
    let mut xc = x.chunks_exact(4);
    for xs in &mut xc {
        for q in 0..4 {
            let y = xs[q][r];
            for (a, v) in acc[q].iter_mut().zip(&xs[q]) {
                *a += y * v;
            }
        }
    }
    // `dot`'s tail is an iterator sum: it starts from the sum of nothing.
    let mut tail = [std::iter::empty::<f64>().sum::<f64>(); W];
    for xs in xc.remainder() {
        let y = xs[r];
        for (t, v) in tail.iter_mut().zip(xs) {
            *t += y * v;
        }
    }
    std::array::from_fn(|l| (acc[0][l] + acc[1][l]) + (acc[2][l] + acc[3][l]) + tail[l])
}

/// `col_j[i] -= L[j + i][k] · L[j][k]` for the finished columns `k` of `ks` in turn (`done`
/// holds the columns before j, column-major with n rows): one pass, the same operations
/// per entry as one pass per column.
#[inline(always)]
fn subtract_columns<const G: usize>(
    col_j: &mut [f64],
    done: &[f64],
    ks: &[usize; G],
    j: usize,
    n: usize,
) {
    let m = col_j.len();
    let cols: [&[f64]; G] = std::array::from_fn(|g| &done[ks[g] * n + j..ks[g] * n + j + m]);
    let ls: [f64; G] = std::array::from_fn(|g| done[ks[g] * n + j]);
    for (i, x) in col_j.iter_mut().enumerate() {
        let mut v = *x;
        for g in 0..G {
            v -= cols[g][i] * ls[g];
        }
        *x = v;
    }
}

/// `a · b` bit for bit as nalgebra's `dot` computes it for dynamically sized vectors (eight
/// accumulators over blocks of eight, folded into the sum in pairs, then the rest one by
/// one), without its views and generic dispatch.
pub(crate) fn nalgebra_dot(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(
        a.len(),
        b.len(),
        "dot product of vectors of different lengths"
    );
    let mut acc = [0.0; 8];
    let mut ca = a.chunks_exact(8);
    let mut cb = b.chunks_exact(8);
    for (x, y) in (&mut ca).zip(&mut cb) {
        for q in 0..8 {
            acc[q] += x[q] * y[q];
        }
    }
    let mut res = 0.0;
    res += acc[0] + acc[4];
    res += acc[1] + acc[5];
    res += acc[2] + acc[6];
    res += acc[3] + acc[7];
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        res += x * y;
    }
    res
}

/// Gives `v` a capacity of at least `cap`.
pub(crate) fn reserve_to<T>(v: &mut Vec<T>, cap: usize) {
    if v.capacity() < cap {
        v.reserve(cap - v.len());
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

    #[test]
    fn half_solves_compose_and_gram_matrices_are_symmetric_dots() {
        for n in [1, 5, 23, 70] {
            let b = DMatrix::from_fn(n, n, |i, j| ((i * 5 + j * 11) % 13) as f64 / 13.0 - 0.45);
            let a = &b * b.transpose() + DMatrix::identity(n, n) * 0.2;
            let c = Chol::new(&a).unwrap();
            for k in [1, 5, 11, 12, 13, 30] {
                let data: Vec<f64> = (0..n * k)
                    .map(|x| ((x * 7919) % 101) as f64 / 50.0 - 1.0)
                    .collect();
                let mut full = data.clone();
                c.solve_columns_in_place(&mut full);
                let mut half = data.clone();
                c.forward_columns_in_place(&mut half);
                let mut gram = vec![f64::NAN; k * k];
                gram_into(&half, n, &mut gram);
                for col in half.chunks_exact_mut(n) {
                    c.backward_in_place(col);
                }
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&half), bits(&full), "n {n}, k {k}");
                // Yᵀ Y = Bᵀ A⁻¹ B.
                let bm = DMatrix::from_column_slice(n, k, &data);
                let expected = bm.transpose() * DMatrix::from_column_slice(n, k, &full);
                let g = DMatrix::from_column_slice(k, k, &gram);
                assert!(
                    (&g - &expected).amax() < 1e-9 * expected.amax(),
                    "n {n}, k {k}"
                );
                assert_eq!(bits(g.as_slice()), bits(g.transpose().as_slice()));
                // The same columns as lanes: the same half solves and Gram matrix.
                if k <= LANES && n <= LANE_DIM {
                    let mut lanes = vec![[f64::NAN; LANES]; n];
                    for (l, col) in data.chunks_exact(n).enumerate() {
                        for (row, &v) in lanes.iter_mut().zip(col) {
                            row[l] = v;
                        }
                    }
                    for row in &mut lanes {
                        row[k..].fill(0.0);
                    }
                    c.forward_lanes_in_place(&mut lanes);
                    let mut forward = data.clone();
                    c.forward_columns_in_place(&mut forward);
                    for (l, col) in forward.chunks_exact(n).enumerate() {
                        for (row, &v) in lanes.iter().zip(col) {
                            assert_eq!(row[l].to_bits(), v.to_bits(), "n {n}, k {k}");
                        }
                    }
                    let mut from_lanes = vec![f64::NAN; k * k];
                    gram_of_lanes(&lanes, k, &mut from_lanes);
                    assert_eq!(bits(&from_lanes), bits(&gram), "n {n}, k {k}");
                    #[cfg(target_arch = "x86_64")]
                    {
                        gram_of_lanes_portable(&lanes, k, &mut from_lanes);
                        assert_eq!(bits(&from_lanes), bits(&gram), "n {n}, k {k}");
                    }
                }
            }
        }
    }

    #[test]
    fn small_factors_are_bit_identical_to_portable_ones() {
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        // The lower triangles that the solves read: L row-major and column-major.
        let lower = |c: &Chol| {
            let n = c.n;
            let rows: Vec<f64> = (0..n)
                .flat_map(|i| c.l[i * n..i * n + i + 1].to_vec())
                .collect();
            let cols: Vec<f64> = (0..n)
                .flat_map(|j| c.lt[j * n + j..(j + 1) * n].to_vec())
                .collect();
            (bits(&rows), bits(&cols), bits(&c.inv_diag))
        };
        for n in 1..=SMALL {
            for seed in 0..4 {
                let b = DMatrix::from_fn(n, n, |i, j| {
                    // Seed 3: two uncoupled blocks (zeros below the diagonal, skipped).
                    if seed == 3 && (i < n / 2) != (j < n / 2) {
                        0.0
                    } else {
                        ((i * 5 + j * 11 + seed * 3) % 13) as f64 / 13.0 - 0.45
                    }
                });
                let a = &b * b.transpose() + DMatrix::identity(n, n) * 0.2;
                let mut portable = Chol::default();
                assert!(portable.factor_portable(a.as_slice(), n));
                let mut dispatched = Chol::default();
                assert!(dispatched.factor_slice(a.as_slice(), n));
                assert_eq!(lower(&dispatched), lower(&portable), "n {n}, seed {seed}");
                let mut bad = a.clone();
                bad[(n - 1, n - 1)] = -1.0;
                assert!(!dispatched.factor_slice(bad.as_slice(), n));
            }
        }
    }

    #[test]
    fn dots_are_bit_identical_to_nalgebras() {
        for n in 0..40 {
            let a = DVector::from_fn(n, |i, _| ((i * 7919) % 97) as f64 / 13.0 - 3.3);
            let b = DVector::from_fn(n, |i, _| ((i * 104729) % 89) as f64 / 7.0 - 5.9);
            let (x, y) = (nalgebra_dot(a.as_slice(), b.as_slice()), a.dot(&b));
            assert_eq!(x.to_bits(), y.to_bits(), "length {n}");
        }
    }

    #[test]
    fn multi_column_solves_are_bit_identical_to_single_solves() {
        for n in [1, 3, 4, 5, 9, 23] {
            let b = DMatrix::from_fn(n, n, |i, j| ((i * 5 + j * 11) % 13) as f64 / 13.0 - 0.45);
            let a = &b * b.transpose() + DMatrix::identity(n, n) * 0.2;
            let c = Chol::new(&a).unwrap();
            for k in [1, 7, 8, 9, 17] {
                let data: Vec<f64> = (0..n * k)
                    .map(|x| ((x * 7919) % 101) as f64 / 50.0 - 1.0)
                    .collect();
                let mut single = data.clone();
                for col in single.chunks_exact_mut(n) {
                    c.solve_in_place(col);
                }
                let mut all = data.clone();
                c.solve_columns_in_place(&mut all);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&all), bits(&single), "n {n}, k {k}");
                // Some columns only, in any order; the others stay as they were.
                let cols: Vec<usize> = (0..k).rev().step_by(2).collect();
                let mut some = data.clone();
                c.solve_selected_in_place(&mut some, &cols);
                for j in 0..k {
                    let expected = if cols.contains(&j) { &single } else { &data };
                    let r = j * n..(j + 1) * n;
                    assert_eq!(
                        bits(&some[r.clone()]),
                        bits(&expected[r]),
                        "n {n}, column {j}"
                    );
                }
            }
        }
    }
}
