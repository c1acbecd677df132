//! The linear solver of the screened Poisson reconstruction: conjugate gradients
//! preconditioned by a geometric multigrid V-cycle on a hierarchy of regular node grids.
//!
//! The operator on level `l` (node spacing `2^l` fine cells, zero Dirichlet boundary) is
//! `A_l = 2^l·K_l + β·Σ_p a_p·b_p b_pᵀ`, where `K_l` is the 7-point graph Laplacian (in
//! grid units), `b_p` the weights of sample `p` on that level (a separable tent kernel,
//! trilinear interpolation for half-width 1) and `β·a_p` its screening coefficient. With
//! trilinear prolongation `P` and restriction `Pᵀ`, the screening part is Galerkin for
//! trilinear weights (`Pᵀ S_l P = S_{l+1}`), approximately so for wider kernels, and the
//! Laplacian part is so up to the usual 2× scaling per level in 3-D, which the `2^l`
//! factor accounts for.
//!
//! Smoothing is damped Jacobi with diagonal `7·2^l + Σ_p β a_p b_p[c]` (the Laplacian
//! damped by 6/7, the screening part by its ℓ¹ row sum, which keeps the iteration
//! convergent however strong the screening). Pre- and post-smoothing are equal, so the
//! V-cycle is a symmetric positive definite preconditioner for CG. Everything runs in a
//! fixed order: the result is bit-for-bit reproducible.
use super::grid::tent_axis;

/// Screening samples on one level. Sample `p` covers the box of nodes starting at linear
/// index `base[p]` with `len[p]` nodes per axis; its per-axis weights are
/// `pool[off[p]..]` (x, then y, then z), its coefficient `coef[p] = β·a_p`.
struct Screen {
    base: Vec<usize>,
    len: Vec<[u32; 3]>,
    off: Vec<usize>,
    pool: Vec<f64>,
    coef: Vec<f64>,
}

impl Screen {
    /// The per-axis weights of sample `p`.
    fn weights(&self, p: usize) -> [&[f64]; 3] {
        let [lx, ly, lz] = self.len[p].map(|l| l as usize);
        let o = self.off[p];
        [
            &self.pool[o..o + lx],
            &self.pool[o + lx..o + lx + ly],
            &self.pool[o + lx + ly..o + lx + ly + lz],
        ]
    }
}

/// Screening assembled per node, for samples whose kernel spans at most 2 nodes per
/// axis: row `rows[r]` couples to its 27 neighbours `(dx, dy, dz) ∈ {−1, 0, 1}³` (index
/// `dx+1 + 3(dy+1) + 9(dz+1)`) with weights `vals[r]`. Cheaper than per-sample work
/// on coarse levels, where many samples share a node.
struct Stencil {
    rows: Vec<usize>,
    vals: Vec<[f64; 27]>,
}

struct Level {
    dims: [usize; 3],
    /// Worker threads.
    threads: usize,
    /// Laplacian factor `2^l`.
    lap: f64,
    /// Samples handled one by one.
    screen: Screen,
    /// Samples assembled into node stencils.
    stencil: Stencil,
    /// Inverse Jacobi diagonal (0 on boundary nodes, which stay 0).
    inv_diag: Vec<f64>,
}

/// Convergence report of [`ScreenedPoisson::solve`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SolveInfo {
    /// CG iterations done.
    pub iterations: usize,
    /// Final `‖b − A x‖ / ‖b‖`.
    pub relative_residual: f64,
}

/// The screened Poisson system on a grid hierarchy.
pub(crate) struct ScreenedPoisson {
    levels: Vec<Level>,
    /// Worker threads (≥ 1).
    threads: usize,
    /// Jacobi sweeps before and after each coarse-grid correction.
    sweeps: usize,
}

fn node_count(d: [usize; 3]) -> usize {
    d[0] * d[1] * d[2]
}

/// Arrays shorter than this are processed on one thread.
const PAR_MIN: usize = 1 << 16;

/// Worker threads for `requested` (0: the available parallelism, at most 4). Results
/// never depend on it: each output entry is computed by exactly one thread, and
/// reductions use a fixed split.
pub(crate) fn thread_count(requested: usize) -> usize {
    if requested > 0 {
        requested
    } else {
        std::thread::available_parallelism().map_or(1, |n| n.get().min(4))
    }
}

/// Calls `f(start, chunk)` on contiguous chunks of `out` (chunk starts are multiples of
/// `align`), on `t` threads when `out` is large.
fn par_chunks(t: usize, out: &mut [f64], align: usize, f: impl Fn(usize, &mut [f64]) + Sync) {
    if t <= 1 || out.len() < PAR_MIN {
        f(0, out);
        return;
    }
    let units = out.len().div_ceil(align);
    let per = units.div_ceil(t) * align;
    std::thread::scope(|s| {
        let mut rest = out;
        let mut start = 0;
        let f = &f;
        while !rest.is_empty() {
            let take = per.min(rest.len());
            let (chunk, tail) = rest.split_at_mut(take);
            rest = tail;
            if rest.is_empty() {
                f(start, chunk);
            } else {
                s.spawn(move || f(start, chunk));
            }
            start += take;
        }
    });
}

/// Sets the boundary nodes of `v` (a node array of `dims`) to zero.
fn zero_boundary(dims: [usize; 3], v: &mut [f64]) {
    let [nx, ny, nz] = dims;
    for k in 0..nz {
        for j in 0..ny {
            let row = (k * ny + j) * nx;
            if k == 0 || k == nz - 1 || j == 0 || j == ny - 1 {
                v[row..row + nx].fill(0.0);
            } else {
                v[row] = 0.0;
                v[row + nx - 1] = 0.0;
            }
        }
    }
}

/// Whether a node grid of `dims` has interior nodes (at least 3 along every axis).
fn has_interior(dims: [usize; 3]) -> bool {
    dims.iter().all(|&d| d >= 3)
}

/// Whether a level assembles its small-kernel samples into node stencils.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Assembly {
    Always,
    /// When the stencils take less work than the samples (many samples per node).
    IfCheaper,
}

/// Whether stencils beat per-sample work for the samples with half-width ≤ 1: an
/// estimate from how many distinct nodes their kernels touch (27 products per stencil
/// row against about 24 operations per sample).
fn stencils_cheaper(dims: [usize; 3], samples: &[[f64; 3]], radii: &[f64], coef: &[f64]) -> bool {
    if !has_interior(dims) {
        return false;
    }
    let mut touched = vec![false; node_count(dims)];
    let (mut rows, mut eligible) = (0usize, 0usize);
    let mut w = Vec::new();
    for ((u, &r), &c) in samples.iter().zip(radii).zip(coef) {
        if c == 0.0 || r > 1.0 {
            continue;
        }
        eligible += 1;
        let mut first = [0usize; 3];
        let mut len = [0usize; 3];
        for a in 0..3 {
            first[a] = tent_axis(u[a], r, 1, dims[a] - 2, &mut w);
            len[a] = w.len();
        }
        for k in 0..len[2] {
            for j in 0..len[1] {
                for i in 0..len[0] {
                    let n = first[0] + i + dims[0] * (first[1] + j + dims[1] * (first[2] + k));
                    if !touched[n] {
                        touched[n] = true;
                        rows += 1;
                    }
                }
            }
        }
    }
    rows * 27 < eligible * 24
}

impl Level {
    /// Level with node `dims`, Laplacian factor `lap`, samples at grid-unit `samples` with
    /// kernel half-widths `radii` (in this level's cells) and coefficients `coef`
    /// (samples with a zero coefficient are left out). Per `assembly`, samples whose
    /// kernel spans at most 2 nodes per axis go into node stencils.
    fn new(
        dims: [usize; 3],
        lap: f64,
        samples: &[[f64; 3]],
        radii: &[f64],
        coef: &[f64],
        assembly: Assembly,
    ) -> Level {
        let assemble = match assembly {
            Assembly::Always => true,
            Assembly::IfCheaper => stencils_cheaper(dims, samples, radii, coef),
        };
        let mut screen = Screen {
            base: Vec::new(),
            len: Vec::new(),
            off: Vec::new(),
            pool: Vec::new(),
            coef: Vec::new(),
        };
        let mut stencil = Stencil {
            rows: Vec::new(),
            vals: Vec::new(),
        };
        let mut row_of: Vec<u32> = if assemble {
            vec![u32::MAX; node_count(dims)]
        } else {
            Vec::new()
        };
        let (sy, sz) = (dims[0], dims[0] * dims[1]);
        let mut diag = vec![7.0 * lap; node_count(dims)];
        let mut w: [Vec<f64>; 3] = Default::default();
        // Interior nodes only: boundary values are fixed at zero. A level without interior
        // nodes (fewer than 3 along an axis) has no unknowns, so no sample acts on it: its
        // operator is zero and its correction nothing. (Kernels placed on its boundary
        // nodes would give stencil rows whose neighbours lie outside the grid.)
        let n = if has_interior(dims) {
            samples.len().min(radii.len()).min(coef.len())
        } else {
            0
        };
        for p in 0..n {
            let c = coef[p];
            if c == 0.0 {
                continue;
            }
            let mut first = [0usize; 3];
            for a in 0..3 {
                first[a] = tent_axis(samples[p][a], radii[p], 1, dims[a] - 2, &mut w[a]);
            }
            let b = first[0] + sy * first[1] + sz * first[2];
            let [wx, wy, wz] = [&w[0], &w[1], &w[2]];
            // l1 row sums of the screening part: Σ_j S_ij = c·w_i (weights sum to 1).
            for (k, wk) in wz.iter().enumerate() {
                for (j, wj) in wy.iter().enumerate() {
                    let row = b + k * sz + j * sy;
                    for (i, wi) in wx.iter().enumerate() {
                        diag[row + i] += c * wk * wj * wi;
                    }
                }
            }
            if assemble && w.iter().all(|v| v.len() <= 2) {
                // Node (i, j, k) of the box couples to every node (i', j', k') of it.
                let node = |i: usize, j: usize, k: usize| b + i + j * sy + k * sz;
                for (k, wk) in wz.iter().enumerate() {
                    for (j, wj) in wy.iter().enumerate() {
                        for (i, wi) in wx.iter().enumerate() {
                            let r = node(i, j, k);
                            let slot = if row_of[r] == u32::MAX {
                                row_of[r] = stencil.rows.len() as u32;
                                stencil.rows.push(r);
                                stencil.vals.push([0.0; 27]);
                                stencil.vals.len() - 1
                            } else {
                                row_of[r] as usize
                            };
                            let wr = c * wi * wj * wk;
                            let vals = &mut stencil.vals[slot];
                            for (k2, wk2) in wz.iter().enumerate() {
                                for (j2, wj2) in wy.iter().enumerate() {
                                    for (i2, wi2) in wx.iter().enumerate() {
                                        let s = (i2 + 1 - i) + 3 * (j2 + 1 - j) + 9 * (k2 + 1 - k);
                                        vals[s] += wr * wi2 * wj2 * wk2;
                                    }
                                }
                            }
                        }
                    }
                }
            } else {
                screen.off.push(screen.pool.len());
                for v in &w {
                    screen.pool.extend_from_slice(v);
                }
                screen
                    .len
                    .push([w[0].len() as u32, w[1].len() as u32, w[2].len() as u32]);
                screen.base.push(b);
                screen.coef.push(c);
            }
        }
        let mut inv_diag: Vec<f64> = diag.iter().map(|d| 1.0 / d).collect();
        zero_boundary(dims, &mut inv_diag);
        Level {
            dims,
            threads: 1,
            lap,
            screen,
            stencil,
            inv_diag,
        }
    }

    /// `out = A x` (boundary entries of `x` must be zero; those of `out` are set to zero).
    fn apply(&self, x: &[f64], out: &mut [f64]) {
        let [nx, ny, nz] = self.dims;
        let sy = nx;
        let sz = nx * ny;
        let lap = self.lap;
        par_chunks(self.threads, out, sz, |start, chunk| {
            let k0 = start / sz;
            let k1 = k0 + chunk.len() / sz;
            for k in k0.max(1)..k1.min(nz - 1) {
                for j in 1..ny - 1 {
                    let row = (k * ny + j) * nx;
                    for i in row + 1..row + nx - 1 {
                        let s = x[i - 1] + x[i + 1] + x[i - sy] + x[i + sy] + x[i - sz] + x[i + sz];
                        chunk[i - start] = lap * (6.0 * x[i] - s);
                    }
                }
            }
        });
        zero_boundary(self.dims, out);
        let sc = &self.screen;
        for p in 0..sc.base.len() {
            let [wx, wy, wz] = sc.weights(p);
            let b = sc.base[p];
            let mut val = 0.0;
            for (k, wk) in wz.iter().enumerate() {
                for (j, wj) in wy.iter().enumerate() {
                    let row = b + k * sz + j * sy;
                    let mut r = 0.0;
                    for (i, wi) in wx.iter().enumerate() {
                        r += wi * x[row + i];
                    }
                    val += wk * wj * r;
                }
            }
            val *= sc.coef[p];
            for (k, wk) in wz.iter().enumerate() {
                for (j, wj) in wy.iter().enumerate() {
                    let row = b + k * sz + j * sy;
                    let v = val * wk * wj;
                    for (i, wi) in wx.iter().enumerate() {
                        out[row + i] += v * wi;
                    }
                }
            }
        }
        let st = &self.stencil;
        if !st.rows.is_empty() {
            let mut offs = [0isize; 27];
            for (s, o) in offs.iter_mut().enumerate() {
                let (dx, dy, dz) = (
                    (s % 3) as isize - 1,
                    ((s / 3) % 3) as isize - 1,
                    (s / 9) as isize - 1,
                );
                *o = dx + dy * sy as isize + dz * sz as isize;
            }
            for (&r, vals) in st.rows.iter().zip(&st.vals) {
                let mut acc = 0.0;
                for (v, o) in vals.iter().zip(&offs) {
                    acc += v * x[(r as isize + o) as usize];
                }
                out[r] += acc;
            }
        }
        // Kernels stay on interior nodes (a grid without any holds no samples), so this
        // only keeps the boundary contract explicit.
        zero_boundary(self.dims, out);
    }

    /// One Jacobi sweep `x += D⁻¹ (b − A x)`, `tmp` as scratch.
    fn smooth(&self, x: &mut [f64], b: &[f64], tmp: &mut [f64]) {
        self.apply(x, tmp);
        let (d, t) = (&self.inv_diag, &*tmp);
        par_chunks(self.threads, x, 1, |s, x| {
            for (i, x) in x.iter_mut().enumerate() {
                *x += (b[s + i] - t[s + i]) * d[s + i];
            }
        });
    }
}

/// Node dims after halving axis `axis`.
fn halved(d: [usize; 3], axis: usize) -> [usize; 3] {
    let mut h = d;
    h[axis] = (d[axis] - 1) / 2 + 1;
    h
}

/// One axis of `Pᵀ`: `dst` (dims of `sd` halved along `axis`) gets
/// `src[2m] + ½ (src[2m − 1] + src[2m + 1])` along that axis.
fn restrict_axis(src: &[f64], sd: [usize; 3], axis: usize, dst: &mut [f64]) {
    let dd = halved(sd, axis);
    let n = sd[axis];
    let ss = [1, sd[0], sd[0] * sd[1]][axis];
    let mut o = 0;
    for k in 0..dd[2] {
        for j in 0..dd[1] {
            for i in 0..dd[0] {
                let mut c = [i, j, k];
                let m = c[axis];
                c[axis] = 2 * m;
                let s0 = c[0] + sd[0] * (c[1] + sd[1] * c[2]);
                let mut v = src[s0];
                if m > 0 {
                    v += 0.5 * src[s0 - ss];
                }
                if 2 * m + 1 < n {
                    v += 0.5 * src[s0 + ss];
                }
                dst[o] = v;
                o += 1;
            }
        }
    }
}

/// One axis of `P`: `dst` (dims `dd`; `src` has them halved along `axis`) gets linear
/// interpolation along that axis, added to it if `add`.
fn prolong_axis(src: &[f64], dd: [usize; 3], axis: usize, dst: &mut [f64], add: bool) {
    let sd = halved(dd, axis);
    let ss = [1, sd[0], sd[0] * sd[1]][axis];
    let mut o = 0;
    for k in 0..dd[2] {
        for j in 0..dd[1] {
            for i in 0..dd[0] {
                let mut c = [i, j, k];
                let m = c[axis];
                c[axis] = m / 2;
                let s0 = c[0] + sd[0] * (c[1] + sd[1] * c[2]);
                let v = if m.is_multiple_of(2) {
                    src[s0]
                } else {
                    0.5 * (src[s0] + src[s0 + ss])
                };
                if add {
                    dst[o] += v;
                } else {
                    dst[o] = v;
                }
                o += 1;
            }
        }
    }
}

/// Scratch arrays of the separable transfers between a level and the next coarser one.
struct Transfer {
    /// Halved along x.
    t1: Vec<f64>,
    /// Halved along x and y.
    t2: Vec<f64>,
}

impl Transfer {
    fn new(fd: [usize; 3]) -> Transfer {
        let d1 = halved(fd, 0);
        let d2 = halved(d1, 1);
        Transfer {
            t1: vec![0.0; node_count(d1)],
            t2: vec![0.0; node_count(d2)],
        }
    }
}

/// `coarse = Pᵀ fine` (fine boundary entries must be zero; coarse boundary set to 0),
/// one axis at a time.
fn restrict(fd: [usize; 3], fine: &[f64], coarse: &mut [f64], tr: &mut Transfer) {
    let d1 = halved(fd, 0);
    let d2 = halved(d1, 1);
    restrict_axis(fine, fd, 0, &mut tr.t1);
    restrict_axis(&tr.t1, d1, 1, &mut tr.t2);
    restrict_axis(&tr.t2, d2, 2, coarse);
    zero_boundary(halved(d2, 2), coarse);
}

/// `fine += P coarse` (coarse boundary entries must be zero, so fine boundary entries
/// get nothing), one axis at a time.
fn prolong_add(coarse: &[f64], fd: [usize; 3], fine: &mut [f64], tr: &mut Transfer) {
    let d1 = halved(fd, 0);
    let d2 = halved(d1, 1);
    // Coarse → (x, y halved) → (x halved) → fine.
    prolong_axis(coarse, d2, 2, &mut tr.t2, false);
    prolong_axis(&tr.t2, d1, 1, &mut tr.t1, false);
    prolong_axis(&tr.t1, fd, 0, fine, true);
}

/// `a·b`, summed in 8 fixed blocks (in parallel when long) added in order: the same
/// result whatever the thread count.
fn dot(t: usize, a: &[f64], b: &[f64]) -> f64 {
    const BLOCKS: usize = 8;
    let n = a.len().min(b.len());
    let per = n.div_ceil(BLOCKS).max(1);
    let mut partial = [0.0f64; BLOCKS];
    let block = |k: usize| -> f64 {
        let (lo, hi) = ((k * per).min(n), ((k + 1) * per).min(n));
        a[lo..hi].iter().zip(&b[lo..hi]).map(|(x, y)| x * y).sum()
    };
    if t <= 1 || n < PAR_MIN {
        for (k, p) in partial.iter_mut().enumerate() {
            *p = block(k);
        }
    } else {
        std::thread::scope(|s| {
            let block = &block;
            let handles: Vec<_> = (1..t)
                .map(|w| {
                    s.spawn(move || {
                        (w..BLOCKS)
                            .step_by(t)
                            .map(|k| (k, block(k)))
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            for k in (0..BLOCKS).step_by(t) {
                partial[k] = block(k);
            }
            for h in handles {
                for (k, v) in h.join().unwrap_or_default() {
                    partial[k] = v;
                }
            }
        });
    }
    partial.iter().sum()
}

/// Work arrays of one level: solution, right-hand side, scratch, and the scratch of the
/// transfers to the next coarser level.
struct Buffers {
    x: Vec<f64>,
    b: Vec<f64>,
    t: Vec<f64>,
    transfer: Transfer,
}

impl ScreenedPoisson {
    /// The system on a grid of `fine_dims` nodes (each `m·2^coarsenings + 1`), with
    /// `coarsenings` coarser levels, screening samples at grid-unit positions `samples`
    /// (fine level) with kernel half-widths `radii` (fine cells, at least 1) and
    /// coefficients `coef`.
    pub(crate) fn new(
        fine_dims: [usize; 3],
        coarsenings: usize,
        samples: &[[f64; 3]],
        radii: &[f64],
        coef: &[f64],
        threads: usize,
    ) -> ScreenedPoisson {
        let threads = thread_count(threads);
        let mut levels = Vec::with_capacity(coarsenings + 1);
        let mut scaled: Vec<[f64; 3]> = samples.to_vec();
        let mut r: Vec<f64> = radii.to_vec();
        for l in 0..=coarsenings {
            let f = 1usize << l;
            let dims = fine_dims.map(|d| (d - 1) / f + 1);
            if l > 0 {
                for u in scaled.iter_mut() {
                    *u = u.map(|c| c * 0.5);
                }
                for x in r.iter_mut() {
                    *x = (*x * 0.5).max(1.0);
                }
            }
            let assembly = if l == 0 {
                Assembly::IfCheaper
            } else {
                Assembly::Always
            };
            let mut level = Level::new(dims, f as f64, &scaled, &r, coef, assembly);
            level.threads = threads;
            levels.push(level);
        }
        ScreenedPoisson {
            levels,
            threads,
            sweeps: 2,
        }
    }

    /// `out = A x` on the finest level.
    pub(crate) fn apply(&self, x: &[f64], out: &mut [f64]) {
        self.levels[0].apply(x, out);
    }

    fn vcycle(&self, l: usize, bufs: &mut [Buffers]) {
        let (head, tail) = bufs.split_at_mut(l + 1);
        let cur = &mut head[l];
        let lev = &self.levels[l];
        if l + 1 == self.levels.len() {
            // Coarsest level: a few hundred nodes at most; Jacobi from zero to
            // convergence (a fixed count keeps the preconditioner linear and symmetric).
            cur.x.fill(0.0);
            let iters = 8 * lev.dims.iter().copied().max().unwrap_or(2) + 20;
            for _ in 0..iters {
                lev.smooth(&mut cur.x, &cur.b, &mut cur.t);
            }
            return;
        }
        // Pre-smoothing from zero: the first sweep is x = D⁻¹ b.
        let (b, d) = (&cur.b, &lev.inv_diag);
        par_chunks(self.threads, &mut cur.x, 1, |s, x| {
            for (i, x) in x.iter_mut().enumerate() {
                *x = b[s + i] * d[s + i];
            }
        });
        for _ in 1..self.sweeps {
            lev.smooth(&mut cur.x, &cur.b, &mut cur.t);
        }
        lev.apply(&cur.x, &mut cur.t);
        let b = &cur.b;
        par_chunks(self.threads, &mut cur.t, 1, |s, t| {
            for (i, t) in t.iter_mut().enumerate() {
                *t = b[s + i] - *t;
            }
        });
        restrict(lev.dims, &cur.t, &mut tail[0].b, &mut cur.transfer);
        self.vcycle(l + 1, bufs);
        let (head, tail) = bufs.split_at_mut(l + 1);
        let cur = &mut head[l];
        prolong_add(&tail[0].x, lev.dims, &mut cur.x, &mut cur.transfer);
        for _ in 0..self.sweeps {
            lev.smooth(&mut cur.x, &cur.b, &mut cur.t);
        }
    }

    fn buffers(&self) -> Vec<Buffers> {
        self.levels
            .iter()
            .map(|l| {
                let n = node_count(l.dims);
                Buffers {
                    x: vec![0.0; n],
                    b: vec![0.0; n],
                    t: vec![0.0; n],
                    transfer: Transfer::new(l.dims),
                }
            })
            .collect()
    }

    /// `z = M r`, one V-cycle (test helper and CG preconditioner); the vectors are swapped
    /// in and out of the top level's buffers rather than copied.
    fn precondition(&self, r: &mut Vec<f64>, z: &mut Vec<f64>, bufs: &mut [Buffers]) {
        std::mem::swap(&mut bufs[0].b, r);
        std::mem::swap(&mut bufs[0].x, z);
        self.vcycle(0, bufs);
        std::mem::swap(&mut bufs[0].b, r);
        std::mem::swap(&mut bufs[0].x, z);
    }

    /// Solves `A x = b` (boundary entries of `b` are ignored) by preconditioned CG from
    /// zero, until `‖r‖ ≤ tolerance·‖b‖` or `max_iterations`.
    pub(crate) fn solve(
        &self,
        b: &[f64],
        max_iterations: usize,
        tolerance: f64,
    ) -> (Vec<f64>, SolveInfo) {
        let dims = self.levels[0].dims;
        let n = node_count(dims);
        let mut x = vec![0.0; n];
        let mut r = b.to_vec();
        zero_boundary(dims, &mut r);
        let bnorm = dot(self.threads, &r, &r).sqrt();
        if !(bnorm > 0.0) {
            return (
                x,
                SolveInfo {
                    iterations: 0,
                    relative_residual: 0.0,
                },
            );
        }
        let mut bufs = self.buffers();
        let mut z = vec![0.0; n];
        let mut q = vec![0.0; n];
        self.precondition(&mut r, &mut z, &mut bufs);
        let mut p = z.clone();
        let mut rz = dot(self.threads, &r, &z);
        let mut rel = 1.0;
        let mut it = 0;
        while it < max_iterations {
            self.apply(&p, &mut q);
            let pq = dot(self.threads, &p, &q);
            if !(pq > 0.0) {
                break;
            }
            let alpha = rz / pq;
            let (pv, qv) = (&p, &q);
            par_chunks(self.threads, &mut x, 1, |s, x| {
                for (i, x) in x.iter_mut().enumerate() {
                    *x += alpha * pv[s + i];
                }
            });
            par_chunks(self.threads, &mut r, 1, |s, r| {
                for (i, r) in r.iter_mut().enumerate() {
                    *r -= alpha * qv[s + i];
                }
            });
            it += 1;
            rel = dot(self.threads, &r, &r).sqrt() / bnorm;
            if rel <= tolerance {
                break;
            }
            self.precondition(&mut r, &mut z, &mut bufs);
            let rz_new = dot(self.threads, &r, &z);
            let beta = rz_new / rz;
            rz = rz_new;
            let zv = &z;
            par_chunks(self.threads, &mut p, 1, |s, p| {
                for (i, p) in p.iter_mut().enumerate() {
                    *p = zv[s + i] + beta * *p;
                }
            });
        }
        (
            x,
            SolveInfo {
                iterations: it,
                relative_residual: rel,
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn system() -> ScreenedPoisson {
        let dims = [17, 9, 13];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let samples: Vec<[f64; 3]> = (0..300)
            .map(|_| {
                [
                    rng.gen_range(1.0..15.0),
                    rng.gen_range(1.0..7.0),
                    rng.gen_range(1.0..11.0),
                ]
            })
            .collect();
        let coef: Vec<f64> = (0..300).map(|_| rng.gen_range(0.5..8.0)).collect();
        let radii: Vec<f64> = (0..300).map(|_| rng.gen_range(1.0..3.0)).collect();
        ScreenedPoisson::new(dims, 2, &samples, &radii, &coef, 1)
    }

    fn random_interior(dims: [usize; 3], seed: u64) -> Vec<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut v: Vec<f64> = (0..node_count(dims))
            .map(|_| rng.gen_range(-1.0..1.0))
            .collect();
        zero_boundary(dims, &mut v);
        v
    }

    #[test]
    fn operator_and_preconditioner_are_symmetric() {
        let s = system();
        let d = s.levels[0].dims;
        let (mut x, mut y) = (random_interior(d, 1), random_interior(d, 2));
        let n = x.len();
        let (mut ax, mut ay) = (vec![0.0; n], vec![0.0; n]);
        s.apply(&x, &mut ax);
        s.apply(&y, &mut ay);
        assert!((dot(1, &y, &ax) - dot(1, &x, &ay)).abs() < 1e-9 * dot(1, &x, &ax).abs());
        assert!(dot(1, &x, &ax) > 0.0);
        let mut bufs = s.buffers();
        s.precondition(&mut x, &mut ax, &mut bufs);
        s.precondition(&mut y, &mut ay, &mut bufs);
        assert!((dot(1, &y, &ax) - dot(1, &x, &ay)).abs() < 1e-9 * dot(1, &x, &ax).abs());
        assert!(dot(1, &x, &ax) > 0.0);
    }

    /// Per-axis coarse index and weight pairs of trilinear prolongation for fine `i`.
    fn parents(i: usize) -> [(usize, f64); 2] {
        if i.is_multiple_of(2) {
            [(i / 2, 1.0), (i / 2, 0.0)]
        } else {
            [(i / 2, 0.5), (i / 2 + 1, 0.5)]
        }
    }

    /// Reference prolongation: each interior fine node gathers from its parents.
    fn prolong_reference(cd: [usize; 3], coarse: &[f64], fd: [usize; 3]) -> Vec<f64> {
        let mut fine = vec![0.0; node_count(fd)];
        for k in 1..fd[2] - 1 {
            for j in 1..fd[1] - 1 {
                for i in 1..fd[0] - 1 {
                    let mut s = 0.0;
                    for (ck, wk) in parents(k) {
                        for (cj, wj) in parents(j) {
                            for (ci, wi) in parents(i) {
                                s += wk * wj * wi * coarse[ci + cd[0] * (cj + cd[1] * ck)];
                            }
                        }
                    }
                    fine[i + fd[0] * (j + fd[1] * k)] = s;
                }
            }
        }
        fine
    }

    #[test]
    fn separable_transfers_are_trilinear_and_transposed() {
        let fd = [9, 5, 7];
        let cd = [5, 3, 4];
        let f = random_interior(fd, 3);
        let c = random_interior(cd, 4);
        let mut tr = Transfer::new(fd);
        let mut rf = vec![0.0; node_count(cd)];
        restrict(fd, &f, &mut rf, &mut tr);
        let mut pc = vec![0.0; node_count(fd)];
        prolong_add(&c, fd, &mut pc, &mut tr);
        let want = prolong_reference(cd, &c, fd);
        assert!(pc.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-14));
        assert!((dot(1, &rf, &c) - dot(1, &f, &pc)).abs() < 1e-12);
    }

    #[test]
    fn result_does_not_depend_on_threads() {
        // Large enough for the parallel paths (more than PAR_MIN nodes).
        let dims = [65, 41, 33];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let samples: Vec<[f64; 3]> = (0..2000)
            .map(|_| {
                [
                    rng.gen_range(2.0..62.0),
                    rng.gen_range(2.0..38.0),
                    rng.gen_range(2.0..30.0),
                ]
            })
            .collect();
        let coef = vec![4.0; 2000];
        let radii = vec![1.0; 2000];
        let b = random_interior(dims, 12);
        let one = ScreenedPoisson::new(dims, 3, &samples, &radii, &coef, 1).solve(&b, 20, 1e-8);
        let three = ScreenedPoisson::new(dims, 3, &samples, &radii, &coef, 3).solve(&b, 20, 1e-8);
        assert_eq!(one, three);
    }

    /// Axis `a` of a permuted grid holds the canonical axis `axes[a]`.
    fn permute<T: Copy>(v: [T; 3], axes: [usize; 3]) -> [T; 3] {
        axes.map(|c| v[c])
    }

    /// Node values of a canonical grid `dims` rearranged for the grid whose axis `a` is
    /// the canonical axis `axes[a]`.
    fn permute_nodes(v: &[f64], dims: [usize; 3], axes: [usize; 3]) -> Vec<f64> {
        let pd = permute(dims, axes);
        let mut out = vec![0.0; v.len()];
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let q = permute([i, j, k], axes);
                    out[q[0] + pd[0] * (q[1] + pd[1] * q[2])] = v[i + dims[0] * (j + dims[1] * k)];
                }
            }
        }
        out
    }

    /// Issue 29 (`palpate recon` panicked with "index out of bounds: the len is 50 but the
    /// index is 55" in `Level::apply`): a flat cloud's thin axis is rounded up to a single
    /// coarsest-level cell, so the coarsest level has 2 nodes along it and no interior node.
    /// Its samples were clamped onto the boundary node 1 and assembled into 27-point
    /// stencils whose +1 neighbour along that axis lies outside the axis: past the end of
    /// the array when the axis is z (on x and y it wrapped into the next row). Here the
    /// coarsest level is 5×5×2 = 50 nodes, as in the report; the same system with the thin
    /// axis along x or y must give the same solution, rearranged.
    #[test]
    fn a_thin_axis_whose_coarsest_level_has_no_interior_solves_along_every_axis() {
        let dims = [33, 33, 9];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(29);
        let samples: Vec<[f64; 3]> = (0..400)
            .map(|_| {
                [
                    rng.gen_range(6.0..26.0),
                    rng.gen_range(6.0..26.0),
                    4.0 + rng.gen_range(-0.3..0.3),
                ]
            })
            .collect();
        let coef = vec![4.0; samples.len()];
        let radii: Vec<f64> = (0..samples.len())
            .map(|_| rng.gen_range(1.0..2.5))
            .collect();
        let b = random_interior(dims, 30);
        let canonical = ScreenedPoisson::new(dims, 3, &samples, &radii, &coef, 1);
        assert_eq!(canonical.levels[3].dims, [5, 5, 2]);
        let (x, info) = canonical.solve(&b, 200, 1e-10);
        assert!(info.relative_residual <= 1e-10, "{info:?}");
        let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(scale > 0.0 && scale.is_finite());
        for axes in [[2, 0, 1], [0, 2, 1], [1, 0, 2]] {
            let ps: Vec<[f64; 3]> = samples.iter().map(|u| permute(*u, axes)).collect();
            let pd = permute(dims, axes);
            let s = ScreenedPoisson::new(pd, 3, &ps, &radii, &coef, 1);
            let (y, info) = s.solve(&permute_nodes(&b, dims, axes), 200, 1e-10);
            assert!(info.relative_residual <= 1e-10, "{axes:?} {info:?}");
            let want = permute_nodes(&x, dims, axes);
            let err = y
                .iter()
                .zip(&want)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(err <= 1e-8 * scale, "{axes:?}: {err} against {scale}");
        }
    }

    /// Grids with no interior node at all (an axis of 1 or 2 nodes) hold no unknowns: the
    /// solution is zero, whatever the samples (a sample used to be clamped to node 1, past
    /// the end of an axis of 1 node).
    #[test]
    fn grids_without_interior_nodes_solve_to_zero() {
        for dims in [[9, 9, 1], [1, 5, 5], [9, 2, 9], [2, 2, 2], [1, 1, 1]] {
            let samples = vec![[0.5, 0.5, 0.5], [3.2, 1.0, 0.0], [-4.0, 9.0, 2.5]];
            let s = ScreenedPoisson::new(dims, 0, &samples, &[1.0, 2.0, 1.0], &[4.0; 3], 1);
            let n = node_count(dims);
            let (x, info) = s.solve(&vec![1.0; n], 10, 1e-8);
            assert_eq!(x, vec![0.0; n], "{dims:?}");
            assert_eq!(info.iterations, 0, "{dims:?}");
            let mut out = vec![1.0; n];
            s.apply(&vec![0.5; n], &mut out);
            assert_eq!(out, vec![0.0; n], "{dims:?}");
        }
    }

    #[test]
    fn converges_to_tolerance() {
        let s = system();
        let d = s.levels[0].dims;
        let b = random_interior(d, 7);
        let (x, info) = s.solve(&b, 100, 1e-10);
        assert!(info.relative_residual <= 1e-10, "{info:?}");
        assert!(info.iterations < 40, "{info:?}");
        let mut ax = vec![0.0; x.len()];
        s.apply(&x, &mut ax);
        let err: f64 = ax
            .iter()
            .zip(&b)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(err <= 1e-9 * dot(1, &b, &b).sqrt());
    }
}
