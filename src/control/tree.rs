//! Cholesky factorisation of a kinematic tree's inertia without fill-in.
//!
//! The joint-space inertia M of a kinematic tree has M[i][j] = 0 unless one of the joints i,
//! j is an ancestor of the other (MuJoCo fills only those entries). Factorised from the
//! leaves to the root (`M = U Uᵀ`, U upper triangular, the order of MuJoCo's `mj_factorM`),
//! the factor keeps that pattern: U[i][k] ≠ 0 only when i is k or one of its ancestors. For
//! the 7-DOF arm with four 4-joint fingers that is 180 of the 276 entries of a dense
//! triangle and about a third of its arithmetic; the dense factor from the root (arm-first)
//! fills in every finger-to-finger block.
//!
//! Each joint's ancestors, root first, are stored with the joint, and the ancestors of its
//! q-th ancestor are their first q entries: every update of the factorisation is a
//! contiguous axpy over such a prefix. [`TreePattern::fits`] checks that a matrix has the
//! pattern's zeros; the controller falls back to the dense [`super::linalg::Chol`] when it
//! has not.
use super::linalg::{with_lanes, LANES, LANE_DIM};

/// The ancestors of every joint of a kinematic tree whose joints are numbered root first
/// (every ancestor before its descendants, as MuJoCo numbers them).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TreePattern {
    n: usize,
    /// Joint k's entries are `start[k]..start[k + 1]` of `idx` (and of a factor's values).
    start: Vec<usize>,
    /// For each joint, its ancestors root first, then the joint itself.
    idx: Vec<usize>,
    /// Ranges of the column-major n×n lower triangle (below the diagonal) outside the
    /// pattern, which [`TreePattern::fits`] checks for zeros.
    off: Vec<(usize, usize)>,
}

impl TreePattern {
    /// The pattern of `n` joints given kinematic chains (the joints from the base to a link,
    /// root first, as [`super::Structure::chains`] holds them); `None` when they do not form
    /// a tree numbered root first, or leave a joint out.
    pub fn from_chains(n: usize, chains: &[Vec<usize>]) -> Option<Self> {
        let mut ancestors: Vec<Option<&[usize]>> = vec![None; n];
        for chain in chains {
            for (k, &j) in chain.iter().enumerate() {
                let prefix = &chain[..k];
                let seen = ancestors.get_mut(j)?;
                if seen.is_some_and(|s| s != prefix) {
                    return None;
                }
                *seen = Some(prefix);
            }
        }
        let mut start = Vec::with_capacity(n + 1);
        let mut idx = Vec::new();
        start.push(0);
        for (k, anc) in ancestors.iter().enumerate() {
            let anc = (*anc)?;
            // Root first and numbered root first; the q-th ancestor's ancestors are the
            // first q (so that every update stays inside the pattern).
            let ordered = anc.windows(2).all(|w| w[0] < w[1]) && anc.last().is_none_or(|&a| a < k);
            if !ordered {
                return None;
            }
            for (q, &a) in anc.iter().enumerate() {
                if ancestors[a]? != &anc[..q] {
                    return None;
                }
            }
            idx.extend_from_slice(anc);
            idx.push(k);
            start.push(idx.len());
        }
        // Below the diagonal of column j, the rows that are not descendants of j.
        let mut off: Vec<(usize, usize)> = Vec::new();
        for j in 0..n {
            for i in j + 1..n {
                if idx[start[i]..start[i + 1]].contains(&j) {
                    continue;
                }
                let at = j * n + i;
                match off.last_mut() {
                    Some((s, len)) if *s + *len == at => *len += 1,
                    _ => off.push((at, 1)),
                }
            }
        }
        Some(Self { n, start, idx, off })
    }

    /// Number of joints.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Entries of the factor (the diagonal included).
    pub fn nonzeros(&self) -> usize {
        self.idx.len()
    }

    /// Whether the n×n matrix stored column-major in `a` is zero below its diagonal outside
    /// the pattern (its upper triangle is not read).
    pub fn fits(&self, a: &[f64]) -> bool {
        a.len() == self.n * self.n
            && self
                .off
                .iter()
                .all(|&(s, len)| a[s..s + len].iter().all(|&x| x == 0.0))
    }
}

/// Values of a factor's row handled together: one AVX register.
const CHUNK: usize = 4;

/// [`CHUNK`] values of a factor's row, aligned as an AVX register.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(32))]
struct Chunk([f64; CHUNK]);

/// The values of `chunks`, one after the other.
fn flat(chunks: &[Chunk]) -> &[f64] {
    // SAFETY: a `Chunk` is `CHUNK` f64 without padding (`repr(C)`, size 8·CHUNK), so the
    // chunks are `CHUNK · len` consecutive f64, borrowed as `chunks` is.
    unsafe { std::slice::from_raw_parts(chunks.as_ptr().cast::<f64>(), chunks.len() * CHUNK) }
}

/// [`flat`] for writing.
fn flat_mut(chunks: &mut [Chunk]) -> &mut [f64] {
    // SAFETY: as in `flat`, borrowed mutably as `chunks` is.
    unsafe {
        std::slice::from_raw_parts_mut(chunks.as_mut_ptr().cast::<f64>(), chunks.len() * CHUNK)
    }
}

/// The factor U of `M = U Uᵀ` for a [`TreePattern`], refactorised in place from step to
/// step.
///
/// Each joint's row (its entries U[a][k] for its ancestors a, root first, then U[k][k]) is
/// stored in [`Chunk`]s, padded with zeros, so that the factorisation updates a row one
/// register at a time.
#[derive(Debug, Clone, Default)]
pub struct TreeChol {
    pattern: TreePattern,
    /// Joint k's row is `val[row[k]..row[k + 1]]`.
    row: Vec<usize>,
    /// Joint k's strict descendants j, highest first, as the first chunk of j's row and the
    /// position of U[k][j] among the values, both counted from the end of k's row:
    /// `desc[desc_start[k]..desc_start[k + 1]]`.
    desc: Vec<(usize, usize)>,
    desc_start: Vec<usize>,
    /// For joint k, (i, c)'s position in M (column-major, `c·n + i`) for the entries of its
    /// row of M's lower triangle (c its ancestors root first, then k).
    gather: Vec<usize>,
    /// The rows of U, padded (see the type's documentation).
    val: Vec<Chunk>,
    /// 1 / U[k][k].
    inv_diag: Vec<f64>,
}

impl TreeChol {
    /// An empty factor for `pattern`, with its buffers allocated.
    pub fn new(pattern: TreePattern) -> Self {
        let n = pattern.n;
        let mut row = Vec::with_capacity(n + 1);
        let mut at = 0;
        for k in 0..n {
            row.push(at);
            at += (pattern.start[k + 1] - pattern.start[k]).div_ceil(CHUNK);
        }
        row.push(at);
        // Joint k is a strict ancestor of j exactly when it is on j's list before j.
        let mut desc_start = Vec::with_capacity(n + 1);
        let mut desc = Vec::with_capacity(pattern.idx.len());
        for k in 0..n {
            desc_start.push(desc.len());
            for j in (k + 1..n).rev() {
                let anc = &pattern.idx[pattern.start[j]..pattern.start[j + 1] - 1];
                // Relative to the end of row k (see `factor_with`).
                if let Some(q) = anc.iter().position(|&a| a == k) {
                    let at = row[j] - row[k + 1];
                    desc.push((at, at * CHUNK + q));
                }
            }
        }
        desc_start.push(desc.len());
        let gather = (0..n)
            .flat_map(|k| {
                let cols = &pattern.idx[pattern.start[k]..pattern.start[k + 1]];
                cols.iter().map(move |&c| c * n + k)
            })
            .collect();
        Self {
            pattern,
            row,
            desc,
            desc_start,
            gather,
            val: vec![Chunk::default(); at],
            inv_diag: vec![0.0; n],
        }
    }

    /// The pattern.
    pub fn pattern(&self) -> &TreePattern {
        &self.pattern
    }

    /// Size n.
    pub fn dim(&self) -> usize {
        self.pattern.n
    }

    /// Joint k's row of U: its ancestors' entries, root first, then the diagonal.
    #[inline(always)]
    #[expect(clippy::expect_used, reason = "an invariant, not input: row length")]
    fn row_of(&self, k: usize) -> &[f64] {
        let p = &self.pattern;
        flat(&self.val[self.row[k]..self.row[k + 1]])
            .get(..p.start[k + 1] - p.start[k])
            .expect("row length")
    }

    /// Factorises the lower triangle of the n×n matrix stored column-major in `a`, which
    /// must have the pattern's zeros ([`TreePattern::fits`]); false when a pivot is not
    /// positive or finite (then `self` holds no usable factor).
    ///
    /// Leaves first, each row finished at once (left-looking): row i of M's lower triangle,
    /// minus `U[i][k] · (row k of U)` over its first entries for every strict descendant k
    /// of i, highest first, then divided by the square root of its diagonal (times its
    /// inverse). Entry by entry these are the subtractions of the right-looking form
    /// (eliminating joint k subtracts `U[i][k] U[j][k]` from M[i][j] for every pair of its
    /// ancestors j ≤ i, the order of MuJoCo's `mj_factorM`) in the same order, but each
    /// [`Chunk`] of a row stays in a register through all its updates.
    pub fn factor(&mut self, a: &[f64]) -> bool {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above).
            return unsafe { self.factor_avx2(a) };
        }
        self.factor_portable(a)
    }

    /// [`TreeChol::factor`] with AVX2 intrinsics: one register per [`Chunk`], the same
    /// multiplications and subtractions as [`TreeChol::factor_portable`] (no fused
    /// multiply-add), so bit-identical results.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn factor_avx2(&mut self, a: &[f64]) -> bool {
        self.factor_with(a, |val, flat, desc, acc| match acc.len() {
            // SAFETY (three arms): the processor supports AVX2 (this function's feature),
            // and `factor_with` passes the descendants of a row of `acc.len()` chunks
            // within the rows after it (see `update_avx2`).
            1 => unsafe { update_avx2::<1>(val, flat, desc, acc) },
            2 => unsafe { update_avx2::<2>(val, flat, desc, acc) },
            3 => unsafe { update_avx2::<3>(val, flat, desc, acc) },
            _ => update_portable(val, flat, desc, acc),
        })
    }

    /// [`TreeChol::factor`] on any processor.
    fn factor_portable(&mut self, a: &[f64]) -> bool {
        self.factor_with(a, update_portable)
    }

    /// The factorisation, with `update(val, flat, desc, row)` subtracting the descendants'
    /// products from a row (see [`update_portable`]).
    #[inline(always)]
    fn factor_with(
        &mut self,
        a: &[f64],
        update: impl Fn(&[Chunk], &[f64], &[(usize, usize)], &mut [Chunk]),
    ) -> bool {
        let TreePattern { n, start, .. } = &self.pattern;
        let n = *n;
        debug_assert_eq!(a.len(), n * n);
        for i in (0..n).rev() {
            let (s, len) = (start[i], start[i + 1] - start[i]);
            let (r0, r1) = (self.row[i], self.row[i + 1]);
            // The descendants' rows come after row i.
            let (head, tail) = self.val.split_at_mut(r1);
            let row = &mut head[r0..];
            for (v, &at) in flat_mut(row).iter_mut().zip(&self.gather[s..s + len]) {
                *v = a[at];
            }
            let desc = &self.desc[self.desc_start[i]..self.desc_start[i + 1]];
            update(tail, flat(tail), desc, row);
            // The diagonal is in the last chunk.
            let (diag, lane) = (row.len() - 1, (len - 1) % CHUNK);
            let d = row[diag].0[lane];
            if !(d > 0.0) || !d.is_finite() {
                return false;
            }
            let d = d.sqrt();
            let inv = 1.0 / d;
            self.inv_diag[i] = inv;
            for c in row.iter_mut() {
                for x in &mut c.0 {
                    *x *= inv;
                }
            }
            for (l, x) in row[diag].0.iter_mut().enumerate() {
                if l == lane {
                    *x = d;
                } else if l > lane {
                    // The padding stays zero.
                    *x = 0.0;
                }
            }
        }
        true
    }

    /// Smallest squared pivot U[k][k]².
    #[expect(clippy::expect_used, reason = "an invariant, not input: diagonal")]
    pub fn min_pivot(&self) -> f64 {
        (0..self.dim())
            .map(|k| self.row_of(k).last().expect("diagonal").powi(2))
            .fold(f64::INFINITY, f64::min)
    }

    /// Solves M x = b in place.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        self.forward_in_place(b);
        self.backward_in_place(b);
    }

    /// Solves U y = b in place (the first half of [`TreeChol::solve_in_place`]).
    pub fn forward_in_place(&self, b: &mut [f64]) {
        let TreePattern { n, start, idx, .. } = &self.pattern;
        let vals = flat(&self.val);
        debug_assert_eq!(b.len(), *n);
        // Leaves first: y_k is final once its descendants are subtracted.
        for k in (0..*n).rev() {
            let (s, e) = (start[k], start[k + 1] - 1);
            let y = b[k] * self.inv_diag[k];
            b[k] = y;
            for (&a, &u) in idx[s..e].iter().zip(&vals[self.row[k] * CHUNK..]) {
                b[a] -= u * y;
            }
        }
    }

    /// Solves Uᵀ x = y in place (the second half of [`TreeChol::solve_in_place`]).
    pub fn backward_in_place(&self, b: &mut [f64]) {
        let TreePattern { n, start, idx, .. } = &self.pattern;
        let vals = flat(&self.val);
        debug_assert_eq!(b.len(), *n);
        // Root first.
        for k in 0..*n {
            let (s, e) = (start[k], start[k + 1] - 1);
            let s = dot_gather(&vals[self.row[k] * CHUNK..], &idx[s..e], b);
            b[k] = (b[k] - s) * self.inv_diag[k];
        }
    }

    /// M⁻¹ B in place for the columns of B stored one after the other in `data` (n values
    /// each), [`LANES`] columns at a time; each column's arithmetic is that of
    /// [`TreeChol::solve_in_place`], so the results are bit-identical to solving them one
    /// by one.
    pub fn solve_columns_in_place(&self, data: &mut [f64]) {
        self.columns_in_place(data, false);
    }

    /// U⁻¹ B in place for the columns of B (see [`TreeChol::solve_columns_in_place`]), each
    /// bit-identical to [`TreeChol::forward_in_place`]: M⁻¹ = U⁻ᵀ U⁻¹ splits into the two.
    pub fn forward_columns_in_place(&self, data: &mut [f64]) {
        self.columns_in_place(data, true);
    }

    fn columns_in_place(&self, data: &mut [f64], forward_only: bool) {
        let n = self.dim();
        if n == 0 {
            return;
        }
        if n > LANE_DIM {
            for col in data.chunks_exact_mut(n) {
                self.forward_in_place(col);
                if !forward_only {
                    self.backward_in_place(col);
                }
            }
            return;
        }
        for group in data.chunks_mut(LANES * n) {
            with_lanes(n, |x| self.group_in_place(group, forward_only, x));
        }
    }

    /// Up to [`LANES`] columns of [`TreeChol::columns_in_place`] in the lane buffer `x` (n
    /// rows, zeroed).
    #[inline(always)]
    fn group_in_place(&self, group: &mut [f64], forward_only: bool, x: &mut [[f64; LANES]]) {
        let n = self.dim();
        for (l, col) in group.chunks_exact(n).enumerate() {
            for (row, &v) in x.iter_mut().zip(col) {
                row[l] = v;
            }
        }
        self.lanes_in_place(x, forward_only);
        for (l, col) in group.chunks_exact_mut(n).enumerate() {
            for (row, v) in x.iter().zip(col) {
                *v = row[l];
            }
        }
    }

    /// U⁻¹ x for every lane of `x` (n rows, one column per lane), each lane bit-identical to
    /// [`TreeChol::forward_in_place`] of its column.
    pub fn forward_lanes_in_place(&self, x: &mut [[f64; LANES]]) {
        debug_assert_eq!(x.len(), self.dim());
        self.lanes_in_place(x, true);
    }

    /// [`TreeChol::solve_lanes`], compiled for AVX2 when the processor has it.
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

    /// [`TreeChol::solve_lanes`] compiled for AVX2: wider registers, the same operations in
    /// the same order (no fused multiply-add), so bit-identical results.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn solve_lanes_avx2(&self, x: &mut [[f64; LANES]], forward_only: bool) {
        self.solve_lanes(x, forward_only)
    }

    /// M x = b (or U x = b only) for every lane of `x` (n rows), lane by lane the
    /// operations of [`TreeChol::solve_in_place`].
    #[inline(always)]
    fn solve_lanes(&self, x: &mut [[f64; LANES]], forward_only: bool) {
        let TreePattern { n, start, idx, .. } = &self.pattern;
        let vals = flat(&self.val);
        let n = *n;
        for k in (0..n).rev() {
            let (s, e) = (start[k], start[k + 1] - 1);
            let inv = self.inv_diag[k];
            let y: [f64; LANES] = std::array::from_fn(|l| x[k][l] * inv);
            x[k] = y;
            for (&a, &u) in idx[s..e].iter().zip(&vals[self.row[k] * CHUNK..]) {
                for (v, y) in x[a].iter_mut().zip(&y) {
                    *v -= u * y;
                }
            }
        }
        if forward_only {
            return;
        }
        for k in 0..n {
            let (s, e) = (start[k], start[k + 1] - 1);
            let mut acc = [0.0; LANES];
            for (&a, &u) in idx[s..e].iter().zip(&vals[self.row[k] * CHUNK..]) {
                for (t, v) in acc.iter_mut().zip(&x[a]) {
                    *t += u * v;
                }
            }
            let inv = self.inv_diag[k];
            for (v, t) in x[k].iter_mut().zip(&acc) {
                *v = (*v - t) * inv;
            }
        }
    }
}

/// Σ u[q] · x[idx[q]] in order from zero (the lanes of [`TreeChol::solve_lanes`] do the
/// same).
#[inline(always)]
fn dot_gather(u: &[f64], idx: &[usize], x: &[f64]) -> f64 {
    let mut acc = 0.0;
    for (&a, &v) in idx.iter().zip(u) {
        acc += v * x[a];
    }
    acc
}

/// `row` (row i) minus `U[i][k] · (the first chunks of row k)` for the descendants k of
/// `desc` in turn, each given as its row's first chunk in `val` and the position of U[i][k]
/// in `flat` (`val`'s values).
#[inline(always)]
fn update_portable(val: &[Chunk], flat: &[f64], desc: &[(usize, usize)], row: &mut [Chunk]) {
    for &(k, at) in desc {
        let f = flat[at];
        for (acc, u) in row.iter_mut().zip(&val[k..]) {
            for (t, &u) in acc.0.iter_mut().zip(&u.0) {
                *t -= f * u;
            }
        }
    }
}

/// [`update_portable`] with AVX2 intrinsics for a row of `C` chunks, each in a register
/// through all the updates (the same multiplications and subtractions, no fused
/// multiply-add).
///
/// The descendants' positions are not bounds-checked here (that was about a third of the
/// update's instructions): [`TreeChol::new`] placed them, see the safety section.
///
/// # Safety
/// The processor must support AVX2, and for every `(k, at)` of `desc`, `k + C` ≤
/// `val.len()` and `at` < `flat.len()`. [`TreeChol::factor_with`] passes the descendants of
/// row i (C chunks) and the rows after it: a descendant's row holds every entry of row i
/// and its own diagonal, so it has at least C chunks from its first one k, and U[i][k] at
/// `at` is one of its entries.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[expect(
    clippy::expect_used,
    reason = "an invariant, not input: row of C chunks"
)]
unsafe fn update_avx2<const C: usize>(
    val: &[Chunk],
    flat: &[f64],
    desc: &[(usize, usize)],
    row: &mut [Chunk],
) {
    use std::arch::x86_64::{__m256d, _mm256_mul_pd, _mm256_set1_pd, _mm256_sub_pd};
    let row: &mut [Chunk; C] = row.try_into().expect("row of C chunks");
    // SAFETY: a `Chunk` is four f64 as a `__m256d` is, with its alignment.
    let mut acc: [__m256d; C] = unsafe { std::mem::transmute_copy(row) };
    for &(k, at) in desc {
        // SAFETY: `at` < `flat.len()` (this function's safety section).
        let f = _mm256_set1_pd(unsafe { *flat.get_unchecked(at) });
        // SAFETY: `k + C` ≤ `val.len()` (this function's safety section).
        let u: &[Chunk; C] = unsafe { &*val.as_ptr().add(k).cast::<[Chunk; C]>() };
        for (a, u) in acc.iter_mut().zip(u) {
            // SAFETY: as above.
            let u = unsafe { std::mem::transmute::<Chunk, __m256d>(*u) };
            *a = _mm256_sub_pd(*a, _mm256_mul_pd(f, u));
        }
    }
    // SAFETY: as above.
    *row = unsafe { std::mem::transmute_copy(&acc) };
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    /// A 7-joint arm carrying four 4-joint fingers on its last link.
    fn arm_and_hand() -> (usize, Vec<Vec<usize>>) {
        let arm: Vec<usize> = (0..7).collect();
        let mut chains: Vec<Vec<usize>> = (1..=7).map(|k| arm[..k].to_vec()).collect();
        for f in 0..4 {
            for s in 1..=4 {
                let mut c = arm.clone();
                c.extend((0..s).map(|q| 7 + 4 * f + q));
                chains.push(c);
            }
        }
        (23, chains)
    }

    /// A random SPD matrix with the zeros of `pattern`: B Bᵀ + I for a B with U's pattern.
    fn tree_spd(pattern: &TreePattern, seed: usize) -> DMatrix<f64> {
        let n = pattern.dim();
        let mut b = DMatrix::zeros(n, n);
        for k in 0..n {
            for &a in &pattern.idx[pattern.start[k]..pattern.start[k + 1]] {
                b[(a, k)] = (((a * 31 + k * 17 + seed * 7) % 23) as f64 / 23.0) - 0.4;
            }
        }
        &b * b.transpose() + DMatrix::identity(n, n)
    }

    #[test]
    fn patterns_of_trees_and_of_other_chains() {
        let (n, chains) = arm_and_hand();
        let p = TreePattern::from_chains(n, &chains).unwrap();
        assert_eq!(p.nonzeros(), 7 * 8 / 2 + 4 * (8 + 9 + 10 + 11));
        // Four fingers: below finger f's columns, the later fingers' rows.
        let off: usize = p.off.iter().map(|r| r.1).sum();
        assert_eq!(off, 4 * (12 + 8 + 4));
        // A joint on no chain, a joint after its descendant, two different parents.
        assert!(TreePattern::from_chains(3, &[vec![0, 1]]).is_none());
        assert!(TreePattern::from_chains(2, &[vec![1, 0]]).is_none());
        assert!(TreePattern::from_chains(3, &[vec![0, 2], vec![1, 2]]).is_none());
        // Independent chains (the hand alone) are a forest.
        let hand = TreePattern::from_chains(4, &[vec![0, 1], vec![2, 3]]).unwrap();
        assert_eq!(hand.nonzeros(), 6);
    }

    #[test]
    fn solves_tree_systems_and_rejects_others() {
        let (n, chains) = arm_and_hand();
        let p = TreePattern::from_chains(n, &chains).unwrap();
        let a = tree_spd(&p, 1);
        assert!(p.fits(a.as_slice()));
        let mut dense = a.clone();
        dense[(20, 9)] = 1e-3;
        assert!(!p.fits(dense.as_slice()));
        let mut c = TreeChol::new(p.clone());
        assert!(c.factor(a.as_slice()));
        let b = DVector::from_fn(n, |i, _| i as f64 - 7.5);
        let mut x = b.clone();
        c.solve_in_place(x.as_mut_slice());
        assert!((&a * &x - &b).amax() < 1e-12);
        let eig = a.clone().symmetric_eigen().eigenvalues;
        let min = eig.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!((c.min_pivot() - min).abs() <= c.min_pivot() * 50.0 + 1e-12);
        let mut bad = a.clone();
        bad[(4, 4)] = -1.0;
        assert!(!c.factor(bad.as_slice()));
        bad[(4, 4)] = f64::NAN;
        assert!(!c.factor(bad.as_slice()));
    }

    #[test]
    fn lane_solves_are_bit_identical_to_single_solves() {
        let (n, chains) = arm_and_hand();
        let mut c = TreeChol::new(TreePattern::from_chains(n, &chains).unwrap());
        assert!(c.factor(tree_spd(c.pattern(), 2).as_slice()));
        for k in [1, 11, 12, 13, 25] {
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
            assert_eq!(bits(&all), bits(&single), "k {k}");
            let mut half = data.clone();
            c.forward_columns_in_place(&mut half);
            if k <= LANES {
                let mut lanes = vec![[0.0; LANES]; n];
                for (l, col) in data.chunks_exact(n).enumerate() {
                    for (row, &v) in lanes.iter_mut().zip(col) {
                        row[l] = v;
                    }
                }
                let mut portable = lanes.clone();
                c.forward_lanes_in_place(&mut lanes);
                c.solve_lanes(&mut portable, true);
                for (l, col) in half.chunks_exact(n).enumerate() {
                    for ((row, p), &v) in lanes.iter().zip(&portable).zip(col) {
                        assert_eq!(row[l].to_bits(), v.to_bits(), "k {k}");
                        assert_eq!(p[l].to_bits(), v.to_bits(), "k {k}");
                    }
                }
            }
            for col in half.chunks_exact_mut(n) {
                c.backward_in_place(col);
            }
            assert_eq!(bits(&half), bits(&single), "k {k}");
        }
    }

    /// The right-looking factorisation from the leaves (eliminating joint k subtracts
    /// U[i][k] U[j][k] from M[i][j] for every pair of its ancestors), unpadded rows.
    fn right_looking(p: &TreePattern, a: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let n = p.n;
        let mut val: Vec<f64> = (0..n)
            .flat_map(|k| {
                p.idx[p.start[k]..p.start[k + 1]]
                    .iter()
                    .map(move |&c| (c, k))
            })
            .map(|(c, k)| a[c * n + k])
            .collect();
        let mut inv_diag = vec![0.0; n];
        for k in (0..n).rev() {
            let (s, e) = (p.start[k], p.start[k + 1]);
            let (head, tail) = val.split_at_mut(s);
            let row = &mut tail[..e - s];
            let q = row.len() - 1;
            let d = row[q].sqrt();
            inv_diag[k] = 1.0 / d;
            row[q] = d;
            for x in &mut row[..q] {
                *x *= inv_diag[k];
            }
            for (q, &i) in p.idx[s..s + q].iter().enumerate() {
                let f = row[q];
                for (t, &u) in head[p.start[i]..p.start[i] + q + 1]
                    .iter_mut()
                    .zip(&row[..=q])
                {
                    *t -= f * u;
                }
            }
        }
        (val, inv_diag)
    }

    #[test]
    fn left_looking_factors_are_bit_identical_to_right_looking_ones() {
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let (n, chains) = arm_and_hand();
        // The arm and hand, a lone chain, a forest, and a tree branching at its root.
        let trees = [
            (n, chains),
            (5, (1..=5).map(|k| (0..k).collect()).collect()),
            (4, vec![vec![0, 1], vec![2, 3]]),
            (
                6,
                vec![vec![0, 1, 2], vec![0, 3], vec![0, 3, 4], vec![0, 5]],
            ),
        ];
        for (n, chains) in trees {
            let p = TreePattern::from_chains(n, &chains).unwrap();
            let mut c = TreeChol::new(p.clone());
            for seed in 0..5 {
                let a = tree_spd(&p, seed);
                let (val, inv) = right_looking(&p, a.as_slice());
                for factor in [TreeChol::factor, TreeChol::factor_portable] {
                    assert!(factor(&mut c, a.as_slice()));
                    let rows: Vec<f64> = (0..n).flat_map(|k| c.row_of(k).to_vec()).collect();
                    assert_eq!(bits(&rows), bits(&val), "n {n}, seed {seed}");
                    assert_eq!(bits(&c.inv_diag), bits(&inv), "n {n}, seed {seed}");
                }
            }
        }
    }

    #[test]
    fn avx2_and_portable_factors_are_bit_identical() {
        let (n, chains) = arm_and_hand();
        let mut c = TreeChol::new(TreePattern::from_chains(n, &chains).unwrap());
        let a = tree_spd(c.pattern(), 3);
        assert!(c.factor_portable(a.as_slice()));
        let (val, inv) = (c.val.clone(), c.inv_diag.clone());
        let data: Vec<f64> = (0..n * 12).map(|x| (x % 17) as f64 - 8.0).collect();
        let mut lanes = [[0.0; LANES]; LANE_DIM];
        for (l, col) in data.chunks_exact(n).enumerate() {
            for (row, &v) in lanes.iter_mut().zip(col) {
                row[l] = v;
            }
        }
        let mut portable = lanes;
        c.solve_lanes(&mut portable[..n], false);
        assert!(c.factor(a.as_slice()));
        assert_eq!(c.val, val);
        assert_eq!(c.inv_diag, inv);
        let mut dispatched = data.clone();
        c.solve_columns_in_place(&mut dispatched);
        for (l, col) in dispatched.chunks_exact(n).enumerate() {
            for (row, &v) in portable.iter().zip(col) {
                assert_eq!(row[l].to_bits(), v.to_bits());
            }
        }
    }

    #[test]
    fn the_inertia_uses_the_tree_factor_only_for_matrices_with_its_zeros() {
        use crate::control::nullspace::Inertia;
        let (n, chains) = arm_and_hand();
        let pattern = TreePattern::from_chains(n, &chains).unwrap();
        let tree = tree_spd(&pattern, 4);
        let mut dense = tree.clone();
        dense[(20, 9)] = 0.01;
        dense[(9, 20)] = 0.01;
        let mut inertia = Inertia::for_tree(pattern);
        let b = DVector::from_fn(n, |i, _| (i % 5) as f64 - 2.0);
        for (a, sparse) in [(&tree, true), (&dense, false), (&tree, true)] {
            assert!(inertia.factor(a));
            assert_eq!(inertia.is_sparse(), sparse);
            let x = inertia.solve_vec(&b);
            assert!((a * &x - &b).amax() < 1e-12);
            let jt = DMatrix::from_fn(n, 3, |i, j| ((i + 2 * j) % 7) as f64 - 3.0);
            let y = inertia.solve_matrix(jt.clone());
            assert!((a * y - jt).amax() < 1e-11);
        }
        let mut singular = tree.clone();
        singular[(22, 22)] = 0.0;
        assert!(!inertia.factor(&singular));
    }
}
