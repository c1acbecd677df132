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
        unsafe { mul_fused(a, b, out, m, k) };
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
        unsafe { mul_fused_lower(a, b, out, m, k) };
        return;
    }
    mul_to(a, b, out, m, k, m);
}

/// [`mul_fused`] for the rows j.. of every column j only.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn mul_fused_lower(a: &[f64], b: &[f64], out: &mut [f64], m: usize, k: usize) {
    for (j, col) in out.chunks_exact_mut(m).enumerate() {
        let col = &mut col[j..];
        col.fill(0.0);
        for (p, a_col) in a.chunks_exact(m).enumerate() {
            let bpj = b[j * k + p];
            for (o, x) in col.iter_mut().zip(&a_col[j..]) {
                *o = x.mul_add(bpj, *o);
            }
        }
        for o in col.iter_mut() {
            *o += 0.0;
        }
    }
}

/// Every entry as an FMA chain over the inner dimension from zero, then `+ 0` (which turns
/// a −0 into +0, as `matrixmultiply`'s last FMA does).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn mul_fused(a: &[f64], b: &[f64], out: &mut [f64], m: usize, k: usize) {
    for (j, col) in out.chunks_exact_mut(m).enumerate() {
        col.fill(0.0);
        for (p, a_col) in a.chunks_exact(m).enumerate() {
            let bpj = b[j * k + p];
            for (o, x) in col.iter_mut().zip(a_col) {
                *o = x.mul_add(bpj, *o);
            }
        }
        for o in col.iter_mut() {
            *o += 0.0;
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
