//! The product of two small dense matrices, bit for bit as nalgebra's `&a * &b` computes it
//! for dynamically sized matrices, but without a heap allocation.
//!
//! nalgebra hands products whose four dimensions all exceed 5 to `matrixmultiply`, which
//! allocates its packing buffers on every call; smaller ones it computes column by column
//! (`gemv`), which allocates nothing. On x86-64 with AVX2 and FMA (and without AVX-512),
//! `matrixmultiply`'s kernel computes every entry as one fused multiply-add chain over the
//! inner dimension, starting from zero, then adds zero (`α·ab + 0` with α = 1 in one more
//! FMA): [`mul_to`] does the same, vectorised across the output rows. On any other processor
//! it calls nalgebra itself, so the results are nalgebra's everywhere.
use nalgebra::{DMatrixView, DMatrixViewMut};

/// nalgebra's threshold: `matrixmultiply` is used when every dimension exceeds it.
const SMALL_DIM: usize = 5;

/// `matrixmultiply`'s block of the inner dimension for f64 (`D_KC`): up to it the inner
/// dimension is one block, one FMA chain per entry.
const KC: usize = 256;

/// `out = a b` for `a` (m×k) and `b` (k×n), all column-major slices, with nalgebra's
/// arithmetic (see the module documentation).
pub fn mul_to(a: &[f64], b: &[f64], out: &mut [f64], m: usize, k: usize, n: usize) {
    debug_assert_eq!(a.len(), m * k);
    debug_assert_eq!(b.len(), k * n);
    debug_assert_eq!(out.len(), m * n);
    let va = DMatrixView::from_slice(a, m, k);
    let vb = DMatrixView::from_slice(b, k, n);
    if m <= SMALL_DIM || n <= SMALL_DIM || k <= SMALL_DIM {
        // nalgebra's own gemv path: no allocation.
        DMatrixViewMut::from_slice(out, m, n).gemm(1.0, &va, &vb, 0.0);
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if k <= KC
        && std::arch::is_x86_feature_detected!("fma")
        && std::arch::is_x86_feature_detected!("avx2")
        && !std::arch::is_x86_feature_detected!("avx512f")
    {
        // SAFETY: the processor supports AVX2 and FMA (checked just above).
        unsafe { mul_fused(a, b, out, m, k, false) };
        return;
    }
    out.copy_from_slice((va * vb).as_slice());
}

/// The entries on and below the diagonal of `out = a b` for `a` (m×k) and `b` (k×m), each
/// bit for bit as [`mul_to`] computes it; the entries above the diagonal are left unspecified
/// (a symmetric product's Cholesky factorisation reads only the lower triangle).
pub fn mul_lower_to(a: &[f64], b: &[f64], out: &mut [f64], m: usize, k: usize) {
    debug_assert_eq!(a.len(), m * k);
    debug_assert_eq!(b.len(), k * m);
    debug_assert_eq!(out.len(), m * m);
    #[cfg(target_arch = "x86_64")]
    if m > SMALL_DIM
        && k > SMALL_DIM
        && k <= KC
        && std::arch::is_x86_feature_detected!("fma")
        && std::arch::is_x86_feature_detected!("avx2")
        && !std::arch::is_x86_feature_detected!("avx512f")
    {
        // SAFETY: the processor supports AVX2 and FMA (checked just above).
        unsafe { mul_fused(a, b, out, m, k, true) };
        return;
    }
    mul_to(a, b, out, m, k, m);
}

/// Output rows computed together: two AVX registers per output column.
const TILE: usize = 8;

/// Every entry as an FMA chain over the inner dimension from zero, then `+ 0` (which turns
/// a −0 into +0, as `matrixmultiply`'s last FMA does). The output is computed in tiles of
/// [`TILE`] rows (four for a last block of at most four rows) by two columns, one row per
/// lane, so that the short columns of the task inertias (6 to 12 rows) are vector
/// operations with independent chains. With `lower`, only the tiles that reach the diagonal
/// or below it are computed.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn mul_fused(a: &[f64], b: &[f64], out: &mut [f64], m: usize, k: usize, lower: bool) {
    let n = out.len() / m;
    for r0 in (0..m).step_by(TILE) {
        let w = TILE.min(m - r0);
        let cols = if lower { n.min(r0 + w) } else { n };
        // SAFETY: the processor supports AVX2 and FMA (this function's features).
        unsafe {
            if w > 4 {
                tile_rows::<2>(a, b, out, m, k, r0, w, cols);
            } else {
                tile_rows::<1>(a, b, out, m, k, r0, w, cols);
            }
        }
    }
}

/// Rows r0..r0 + w (w ≤ 4·R) of the columns 0..cols of `out = a b`, R registers of four rows
/// per column, two columns at a time.
///
/// # Safety
/// The processor must support AVX2 and FMA (inlined into [`mul_fused`]).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn tile_rows<const R: usize>(
    a: &[f64],
    b: &[f64],
    out: &mut [f64],
    m: usize,
    k: usize,
    r0: usize,
    w: usize,
    cols: usize,
) {
    use std::arch::x86_64::{_mm256_add_pd, _mm256_fmadd_pd, _mm256_loadu_pd};
    use std::arch::x86_64::{_mm256_set1_pd, _mm256_setzero_pd, _mm256_storeu_pd};
    debug_assert!(w <= 4 * R && R <= 2);
    let zero = _mm256_setzero_pd();
    for j in (0..cols).step_by(2) {
        // The second column of the last pair repeats the first when `cols` is odd.
        let j1 = (j + 1).min(cols - 1);
        let (b0, b1) = (&b[j * k..(j + 1) * k], &b[j1 * k..(j1 + 1) * k]);
        let (mut acc0, mut acc1) = ([zero; R], [zero; R]);
        for p in 0..k {
            // Rows r0.. of column p of `a`: the lanes past the tile's last row read the
            // next column (their results are never stored), or zeros past the end.
            let start = p * m + r0;
            let mut t = [0.0; TILE];
            let s = match a.get(start..start + 4 * R) {
                Some(s) => s,
                None => {
                    let s = &a[start..];
                    t[..s.len()].copy_from_slice(s);
                    &t
                }
            };
            let (y0, y1) = (_mm256_set1_pd(b0[p]), _mm256_set1_pd(b1[p]));
            for r in 0..R {
                // SAFETY: `s` holds 4·R values.
                let x = unsafe { _mm256_loadu_pd(s.as_ptr().add(4 * r)) };
                acc0[r] = _mm256_fmadd_pd(x, y0, acc0[r]);
                acc1[r] = _mm256_fmadd_pd(x, y1, acc1[r]);
            }
        }
        for (c, acc) in [(j, acc0), (j1, acc1)] {
            let mut t = [0.0; TILE];
            for (r, v) in acc.iter().enumerate() {
                // SAFETY: `t` holds 4·R ≤ TILE values.
                unsafe { _mm256_storeu_pd(t.as_mut_ptr().add(4 * r), _mm256_add_pd(*v, zero)) };
            }
            out[c * m + r0..c * m + r0 + w].copy_from_slice(&t[..w]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn products_are_bit_identical_to_nalgebra() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for (m, k, n) in [
            (1, 23, 1),
            (5, 23, 5),
            (6, 23, 6),
            (11, 23, 11),
            (10, 23, 10),
            (8, 23, 8),
            (9, 23, 9),
            (17, 23, 17),
            (7, 64, 12),
            (12, 7, 7),
            (6, 23, 6),
            (12, 23, 12),
            (13, 9, 13),
            (6, 7, 6),
            (9, 16, 3),
        ] {
            for _ in 0..20 {
                let a = DMatrix::from_fn(m, k, |_, _| rng.gen_range(-1.0..1.0));
                let b = DMatrix::from_fn(k, n, |_, _| rng.gen_range(-1.0..1.0));
                let expected = &a * &b;
                let mut out = vec![f64::NAN; m * n];
                mul_to(a.as_slice(), b.as_slice(), &mut out, m, k, n);
                let same = out
                    .iter()
                    .zip(expected.as_slice())
                    .all(|(x, y)| x.to_bits() == y.to_bits());
                assert!(same, "{m}×{k}×{n}");
                if m == n {
                    let mut lower = vec![f64::NAN; m * n];
                    mul_lower_to(a.as_slice(), b.as_slice(), &mut lower, m, k);
                    for j in 0..m {
                        for i in j..m {
                            let (x, y) = (lower[j * m + i], expected[(i, j)]);
                            assert_eq!(x.to_bits(), y.to_bits(), "{m}×{k}: ({i}, {j})");
                        }
                    }
                }
            }
        }
    }
}
