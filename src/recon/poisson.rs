//! Screened Poisson surface reconstruction (after Kazhdan & Hoppe 2013) on a regular grid.
//!
//! The oriented points define a vector field `V = −Σ_p n_p a_p δ_p` (inward normals
//! weighted by the surface area `a_p` each point stands for, from its `k`-th neighbour
//! distance); the indicator function `χ` (≈ 1 inside, 0 outside) minimises
//! `∫‖∇χ − V‖² + β Σ_p a_p (χ(p) − ½)²` with `χ = 0` on the boundary of a grid padded
//! around the data. In grid units (node spacing 1) this is
//! `(K + β Σ_p a_p b_p b_pᵀ) χ = Gᵀ V + β Σ_p a_p b_p / 2`, where `K` is the 7-point
//! Laplacian, `G` the forward difference onto cell faces and `b_p` the weights of a
//! separable tent kernel around `p` whose half-width is the point's spacing (at least one
//! cell: trilinear interpolation for dense points), used both to splat `V` onto the faces
//! and for the screening. A multigrid-preconditioned conjugate gradient solves it.
//! The surface is the level set of `χ` at the area-weighted mean of `χ` over the samples,
//! extracted by [`super::isosurface::marching_tetrahedra`]: closed by construction.
//! Unless `watertight` is set it is then trimmed to within `trim_distance` of the input.
//!
//! Grid: `2^depth` cells along the longest side of the data's bounding box plus margins
//! (`max(4, 2^depth/16)` cells each side); the other axes are rounded up to multiples of
//! `2^(depth−2)` cells for the multigrid hierarchy. The depth is lowered (down to 4) until
//! cells are at least half the median point spacing, so sparse clouds do not turn into
//! isolated dipoles. Memory is about 9 arrays of f64 per node: ≈ 0.15 GB at depth 7,
//! 1.2 GB at depth 8, 10 GB at depth 9.
//!
//! Normals pointing into the object as a whole are detected on a coarse unscreened solve
//! (the indicator at the samples is then about −½ instead of +½) and flipped.
//!
//! The `poisson_reconstruction` crate (0.4) was tried first: it took 30–60 s for
//! 2 000–20 000 points at depth 5 and its solve was unstable (implicit values of
//! 1e17–1e27 with few CG iterations), so this solver replaces it.
use super::cloud::bounds;
use super::error::{check_positive, ReconError};
use super::grid::{corner_offsets, locate, tent_axis, trilinear_weights, ScalarGrid};
use super::isosurface::marching_tetrahedra;
use super::knn::PointIndex;
use super::multigrid::{ScreenedPoisson, SolveInfo};
use super::trim::trim_to_points;
use crate::model::mesh::TriMesh;
use serde::{Deserialize, Serialize};

/// Fewest points a surface is reconstructed from.
pub const MIN_SURFACE_POINTS: usize = 10;

/// Options of [`poisson_surface`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PoissonOptions {
    /// Grid resolution: `2^depth` cells along the longest side (default 7; 4 to 9). For a
    /// 10 cm object, depth 7 gives cells of about 0.9 mm.
    pub depth: u32,
    /// Screening weight β: how strongly the surface is pulled through the points relative
    /// to following the normals (default 4.0, ≥ 0; 0 is plain Poisson).
    pub screening: f64,
    /// Most conjugate-gradient iterations (default 30, at least 1).
    pub max_iterations: usize,
    /// Relative residual at which the solve stops (default 1e-4, > 0; the surface does
    /// not move measurably below that).
    pub tolerance: f64,
    /// Neighbours used to estimate the area each point stands for (default 8, at least 1).
    pub area_neighbours: usize,
    /// Keep the whole closed surface, skipping the trimming (default `false`).
    pub watertight: bool,
    /// When trimming, faces whose centroid is farther than this from every input point
    /// are dropped (m, default 0.005: the default coverage distance).
    pub trim_distance: f64,
    /// Worker threads of the solver (default 1; 0: the available parallelism, at most
    /// 4). The result does not depend on it. One thread is the default because the
    /// machines this runs on are shared and a parallel solve gains little when they are
    /// busy.
    pub threads: usize,
}

impl Default for PoissonOptions {
    fn default() -> Self {
        PoissonOptions {
            depth: 7,
            screening: 4.0,
            max_iterations: 30,
            tolerance: 1e-4,
            area_neighbours: 8,
            watertight: false,
            trim_distance: 0.005,
            threads: 1,
        }
    }
}

impl PoissonOptions {
    fn check(&self) -> Result<(), ReconError> {
        if !(4..=9).contains(&self.depth) {
            return Err(ReconError::option(
                "poisson.depth",
                format!("must be in 4..=9, got {}", self.depth),
            ));
        }
        if !(self.screening.is_finite() && self.screening >= 0.0) {
            return Err(ReconError::option(
                "poisson.screening",
                format!("must be finite and ≥ 0, got {}", self.screening),
            ));
        }
        if self.max_iterations == 0 {
            return Err(ReconError::option(
                "poisson.max_iterations",
                "must be at least 1",
            ));
        }
        if self.area_neighbours == 0 {
            return Err(ReconError::option(
                "poisson.area_neighbours",
                "must be at least 1",
            ));
        }
        check_positive("poisson.tolerance", self.tolerance)?;
        if !self.watertight {
            check_positive("poisson.trim_distance", self.trim_distance)?;
        }
        Ok(())
    }
}

/// Figures of one reconstruction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoissonStats {
    /// Depth of the grid (≤ `PoissonOptions::depth`; lower for sparse points).
    pub depth: u32,
    /// Whether the normals pointed into the object as a whole and were flipped (see
    /// [`indicator_function`]).
    pub flipped_normals: bool,
    /// Grid nodes along x, y, z.
    pub grid_nodes: [usize; 3],
    /// Node spacing (m).
    pub cell_size: f64,
    /// Conjugate-gradient iterations done.
    pub iterations: usize,
    /// Final relative residual of the solve.
    pub relative_residual: f64,
    /// Level of the indicator function that was extracted.
    pub iso_value: f64,
    /// Faces of the closed surface, before trimming.
    pub faces_before_trim: usize,
}

/// The indicator function of [`indicator_function`] with the level to extract.
#[derive(Debug, Clone, PartialEq)]
pub struct Indicator {
    /// `χ` on the grid nodes (≈ 1 inside, 0 outside).
    pub grid: ScalarGrid,
    /// Depth of the grid (≤ the requested one; lower for sparse points).
    pub depth: u32,
    /// Whether the normals pointed into the object and were flipped.
    pub flipped_normals: bool,
    /// The level of the surface (area-weighted mean of `χ` at the samples).
    pub iso_value: f64,
    /// Solver iterations done.
    pub iterations: usize,
    /// Final relative residual.
    pub relative_residual: f64,
}

/// A reconstructed surface with its figures.
#[derive(Debug, Clone, PartialEq)]
pub struct PoissonSurface {
    /// The mesh: closed if `watertight`, else trimmed to the data.
    pub mesh: TriMesh,
    /// Figures of the run.
    pub stats: PoissonStats,
}

/// Placement of the grid around the data.
struct Layout {
    origin: [f64; 3],
    h: f64,
    dims: [usize; 3],
    depth: u32,
    margin: usize,
}

/// Cell size at `depth` for data of largest extent `emax`, and the margin in cells.
fn cell_at(emax: f64, depth: u32) -> (f64, usize) {
    let cells = 1usize << depth;
    let margin = (cells / 16).max(4);
    (emax / (cells - 2 * margin) as f64, margin)
}

/// The grid at the deepest level `≤ depth` (and ≥ 4) whose cells are at least
/// `min_cell`.
fn layout(lo: [f64; 3], hi: [f64; 3], depth: u32, min_cell: f64) -> Result<Layout, ReconError> {
    let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let emax = ext[0].max(ext[1]).max(ext[2]);
    if emax.is_infinite() {
        return Err(ReconError::Degenerate(format!(
            "the points span more than a grid can hold (from {lo:?} to {hi:?})"
        )));
    }
    if !(emax > 0.0) {
        return Err(ReconError::Degenerate(
            "all points coincide; they span no surface".into(),
        ));
    }
    let mut depth = depth;
    while depth > 4 && cell_at(emax, depth).0 < min_cell {
        depth -= 1;
    }
    let (h, margin) = cell_at(emax, depth);
    // Areas are divided by h² (`solve_on`): it must not underflow.
    if !(h * h).is_normal() {
        return Err(ReconError::Degenerate(format!(
            "the points span only {emax:e} m, too little for a grid"
        )));
    }
    let q = 1usize << (depth - 2);
    let mut dims = [0usize; 3];
    let mut origin = [0.0; 3];
    for a in 0..3 {
        let need = (ext[a] / h - 1e-9).ceil().max(0.0) as usize + 2 * margin;
        let c = need.div_ceil(q) * q;
        dims[a] = c + 1;
        origin[a] = 0.5 * (lo[a] + hi[a]) - 0.5 * c as f64 * h;
    }
    Ok(Layout {
        origin,
        h,
        dims,
        depth,
        margin,
    })
}

/// A separable tent kernel on the node grid (see [`tent_axis`]).
#[derive(Default)]
struct Kernel {
    first: [usize; 3],
    w: [Vec<f64>; 3],
}

impl Kernel {
    /// Centred at grid-unit `u` with half-width `r`, on nodes `1..=hi[a]` per axis.
    fn set(&mut self, u: [f64; 3], r: f64, hi: [usize; 3]) {
        for a in 0..3 {
            self.first[a] = tent_axis(u[a], r, 1, hi[a].max(1), &mut self.w[a]);
        }
    }

    /// Calls `f(linear node index, weight)` for every node of the kernel.
    fn for_each(&self, dims: [usize; 3], mut f: impl FnMut(usize, f64)) {
        for (k, wk) in self.w[2].iter().enumerate() {
            for (j, wj) in self.w[1].iter().enumerate() {
                let row =
                    self.first[0] + dims[0] * (self.first[1] + j + dims[1] * (self.first[2] + k));
                for (i, wi) in self.w[0].iter().enumerate() {
                    f(row + i, wk * wj * wi);
                }
            }
        }
    }
}

/// Area each point stands for: `π r² / k` with `r` the distance to its `k`-th nearest
/// other point, clamped to [0.1, 10]× the median (to tame strays and clumps). `None` if
/// the median is zero (mostly duplicated points).
fn point_areas(points: &[[f64; 3]], k: usize) -> Option<Vec<f64>> {
    let index = PointIndex::new(points);
    let k = k.min(points.len().saturating_sub(1)).max(1);
    let mut areas: Vec<f64> = points
        .iter()
        .map(|p| {
            let nn = index.k_nearest(p, k + 1);
            let r = nn.last().map(|x| x.1).unwrap_or(0.0);
            std::f64::consts::PI * r * r / k as f64
        })
        .collect();
    let mut sorted = areas.clone();
    sorted.sort_by(f64::total_cmp);
    let med = sorted[sorted.len() / 2];
    if !(med > 0.0 && med.is_finite()) {
        return None;
    }
    for a in &mut areas {
        *a = a.clamp(0.1 * med, 10.0 * med);
    }
    Some(areas)
}

fn check_inputs(points: &[[f64; 3]], normals: &[[f64; 3]]) -> Result<(), ReconError> {
    if points.is_empty() {
        return Err(ReconError::NoPoints);
    }
    if points.len() < MIN_SURFACE_POINTS {
        return Err(ReconError::TooFewPoints {
            stage: "for a Poisson surface",
            got: points.len(),
            needed: MIN_SURFACE_POINTS,
        });
    }
    if normals.len() != points.len() {
        return Err(ReconError::InvalidInput(format!(
            "{} normals for {} points",
            normals.len(),
            points.len()
        )));
    }
    let bad = |v: &[[f64; 3]]| v.iter().position(|p| !p.iter().all(|c| c.is_finite()));
    if let Some(i) = bad(points) {
        return Err(ReconError::InvalidInput(format!("point {i} is not finite")));
    }
    if let Some(i) = bad(normals) {
        return Err(ReconError::InvalidInput(format!(
            "normal {i} is not finite"
        )));
    }
    Ok(())
}

/// A solved grid with the samples in its units.
struct Solved {
    grid: ScalarGrid,
    info: SolveInfo,
    /// Sample positions in grid units.
    grid_u: Vec<[f64; 3]>,
    /// Sample areas in cells.
    areas: Vec<f64>,
}

impl Solved {
    /// Trilinear value at grid-unit position `u` (clamped into the grid).
    fn at(&self, u: [f64; 3]) -> f64 {
        let dims = self.grid.dims;
        let (b, f) = locate(u, dims);
        let w = trilinear_weights(f);
        let o = corner_offsets(dims);
        let base = b[0] + dims[0] * (b[1] + dims[1] * b[2]);
        (0..8).map(|c| w[c] * self.grid.values[base + o[c]]).sum()
    }

    /// Area-weighted mean of `χ` at the samples.
    fn mean_at_samples(&self) -> f64 {
        let mut num = 0.0;
        let mut den = 0.0;
        for (u, &a) in self.grid_u.iter().zip(&self.areas) {
            num += a * self.at(*u);
            den += a;
        }
        num / den
    }
}

/// Assembles and solves the system on `lay` with screening weight `beta`.
fn solve_on(
    points: &[[f64; 3]],
    normals: &[[f64; 3]],
    areas_m2: Option<&[f64]>,
    lay: &Layout,
    beta: f64,
    opts: &PoissonOptions,
) -> Solved {
    let h = lay.h;
    let dims = lay.dims;
    // Areas in grid units (cells); the kernel half-width of a point is its spacing.
    let areas: Vec<f64> = match areas_m2 {
        Some(a) => a.iter().map(|x| x / (h * h)).collect(),
        None => vec![1.0; points.len()],
    };
    let max_radius = (lay.margin - 1) as f64;
    let radii: Vec<f64> = areas
        .iter()
        .map(|a| a.sqrt().clamp(1.0, max_radius))
        .collect();
    let grid_u: Vec<[f64; 3]> = points
        .iter()
        .map(|p| [0, 1, 2].map(|a| (p[a] - lay.origin[a]) / h))
        .collect();

    // Right-hand side: Gᵀ V plus the screening target, both splatted with each point's
    // tent kernel.
    let mut rhs = vec![0.0; dims[0] * dims[1] * dims[2]];
    let stride = [1, dims[0], dims[0] * dims[1]];
    let mut kernel = Kernel::default();
    for (((u, n), &a), &r) in grid_u.iter().zip(normals).zip(&areas).zip(&radii) {
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if len > 1e-12 {
            for ax in 0..3 {
                // Faces normal to `ax` sit between node `m` and `m + e_ax`, at half-integer
                // positions along `ax`: index them by `m`, kept off the boundary nodes.
                let mut uf = *u;
                uf[ax] -= 0.5;
                let mut hi = dims.map(|d| d - 2);
                hi[ax] = dims[ax] - 3;
                kernel.set(uf, r, hi);
                let val = -n[ax] / len * a;
                kernel.for_each(dims, |m, wt| {
                    rhs[m] -= val * wt;
                    rhs[m + stride[ax]] += val * wt;
                });
            }
        }
        if beta > 0.0 {
            kernel.set(*u, r, dims.map(|d| d - 2));
            let val = beta * a * 0.5;
            kernel.for_each(dims, |m, wt| rhs[m] += val * wt);
        }
    }
    let coef: Vec<f64> = areas.iter().map(|a| beta * a).collect();
    let system = ScreenedPoisson::new(
        dims,
        lay.depth as usize - 2,
        &grid_u,
        &radii,
        &coef,
        opts.threads,
    );
    let (values, info) = system.solve(&rhs, opts.max_iterations, opts.tolerance);
    Solved {
        grid: ScalarGrid {
            origin: lay.origin,
            spacing: h,
            dims,
            values,
        },
        info,
        grid_u,
        areas,
    }
}

/// Depth of the coarse, unscreened solve that checks the normals' orientation.
const CHECK_DEPTH: u32 = 5;

/// Solves for the indicator function of the oriented points (`normals` pointing out of
/// the object; zero normals only take part in the screening).
///
/// The grid is made coarser than `opts.depth` where the points are sparse: cells are no
/// smaller than half the median point spacing. If the normals point into the object as
/// a whole (judged on a coarse unscreened solve: the indicator at the samples is then
/// negative) they are flipped, so the surface always comes out facing away from the
/// solid the normals' majority implies; `flipped_normals` tells.
pub fn indicator_function(
    points: &[[f64; 3]],
    normals: &[[f64; 3]],
    opts: &PoissonOptions,
) -> Result<Indicator, ReconError> {
    opts.check()?;
    check_inputs(points, normals)?;
    let (lo, hi) = bounds(points).ok_or(ReconError::NoPoints)?;
    let areas_m2 = point_areas(points, opts.area_neighbours);
    // Sparse data gets a coarser grid: cells no smaller than half the median spacing.
    let min_cell = areas_m2.as_ref().map_or(0.0, |a| {
        let mut s: Vec<f64> = a.clone();
        s.sort_by(f64::total_cmp);
        0.5 * s[s.len() / 2].sqrt()
    });
    let lay = layout(lo, hi, opts.depth, min_cell)?;
    // Orientation: with outward normals the unscreened indicator is ≈ ½ at the samples
    // (≈ 0 for an open patch), with inward ones ≈ −½. Checked on a coarse grid; inward
    // normals are flipped for the real solve.
    let check_lay = layout(lo, hi, lay.depth.min(CHECK_DEPTH), min_cell)?;
    let check_opts = PoissonOptions {
        max_iterations: 50,
        tolerance: 1e-4,
        ..opts.clone()
    };
    let check = solve_on(
        points,
        normals,
        areas_m2.as_deref(),
        &check_lay,
        0.0,
        &check_opts,
    );
    let flipped = check.mean_at_samples() < 0.0;
    let flipped_normals: Vec<[f64; 3]>;
    let normals = if flipped {
        flipped_normals = normals.iter().map(|n| n.map(|c| -c)).collect();
        &flipped_normals
    } else {
        normals
    };
    let sol = solve_on(
        points,
        normals,
        areas_m2.as_deref(),
        &lay,
        opts.screening,
        opts,
    );
    let iso = sol.mean_at_samples();
    let max = sol
        .grid
        .values
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    if !(iso.is_finite() && max > iso) {
        return Err(ReconError::Degenerate(format!(
            "the indicator function has no inside (level {iso:.3e}, maximum {max:.3e})"
        )));
    }
    let (grid, info) = (sol.grid, sol.info);
    Ok(Indicator {
        grid,
        depth: lay.depth,
        flipped_normals: flipped,
        iso_value: iso,
        iterations: info.iterations,
        relative_residual: info.relative_residual,
    })
}

/// Reconstructs a surface from oriented points: solve, extract, and (unless
/// `opts.watertight`) trim to within `opts.trim_distance` of the points.
pub fn poisson_surface(
    points: &[[f64; 3]],
    normals: &[[f64; 3]],
    opts: &PoissonOptions,
) -> Result<PoissonSurface, ReconError> {
    let ind = indicator_function(points, normals, opts)?;
    let closed = marching_tetrahedra(&ind.grid, ind.iso_value);
    let faces_before_trim = closed.faces.len();
    let mesh = if opts.watertight {
        closed
    } else {
        trim_to_points(&closed, &PointIndex::new(points), opts.trim_distance)
    };
    Ok(PoissonSurface {
        mesh,
        stats: PoissonStats {
            depth: ind.depth,
            flipped_normals: ind.flipped_normals,
            grid_nodes: ind.grid.dims,
            cell_size: ind.grid.spacing,
            iterations: ind.iterations,
            relative_residual: ind.relative_residual,
            iso_value: ind.iso_value,
            faces_before_trim,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::super::topology::edge_report;
    use super::*;

    fn sphere(n: usize, r: f64) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        (0..n)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let rho = (1.0 - z * z).sqrt();
                let phi = golden * i as f64;
                let u = [rho * phi.cos(), rho * phi.sin(), z];
                (u.map(|c| c * r), u)
            })
            .unzip()
    }

    #[test]
    fn sphere_with_exact_normals() {
        let r = 0.05;
        let (p, n) = sphere(4000, r);
        let o = PoissonOptions {
            depth: 6,
            watertight: true,
            ..PoissonOptions::default()
        };
        let s = poisson_surface(&p, &n, &o).map_err(|e| e.to_string());
        let s = s.unwrap_or_else(|e| panic!("{e}"));
        assert!(edge_report(&s.mesh).is_closed());
        let err = s
            .mesh
            .vertices
            .iter()
            .map(|v| ((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() - r).abs())
            .fold(0.0, f64::max);
        assert!(err < 0.5 * s.stats.cell_size, "{err} {:?}", s.stats);
        assert!(s.stats.relative_residual <= 1e-4, "{:?}", s.stats);
        let vol = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        assert!((s.mesh.signed_volume() - vol).abs() < 0.03 * vol);
        assert!(!s.stats.flipped_normals);

        // Inward normals: detected and flipped, same surface.
        let inward: Vec<[f64; 3]> = n.iter().map(|v| v.map(|c| -c)).collect();
        let f = poisson_surface(&p, &inward, &o).unwrap_or_else(|e| panic!("{e}"));
        assert!(f.stats.flipped_normals);
        assert_eq!(f.mesh, s.mesh);
    }

    #[test]
    fn sparse_points_get_a_coarser_grid() {
        // 150 points on a 5 cm sphere: ~14 mm apart, far sparser than depth-7 cells.
        let r = 0.05;
        let (p, n) = sphere(150, r);
        let o = PoissonOptions {
            watertight: true,
            ..PoissonOptions::default()
        };
        let s = poisson_surface(&p, &n, &o).unwrap_or_else(|e| panic!("{e}"));
        assert!(s.stats.depth < 7, "{:?}", s.stats);
        assert!(edge_report(&s.mesh).is_closed());
        let mean = s
            .mesh
            .vertices
            .iter()
            .map(|v| ((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() - r).abs())
            .sum::<f64>()
            / s.mesh.vertices.len() as f64;
        assert!(mean < 0.1 * r, "{mean} {:?}", s.stats);
    }

    /// The grid is by depth, not by extent (issue 29): for every depth the CLI accepts and
    /// bounding boxes from 10^-12 m to 10^12 m across, flat, linear or not, near the origin
    /// or 10^12 m from it, at most 2^depth + 1 nodes along an axis and at least 9, a whole
    /// number of coarsest cells, and the data inside the margins. Coincident or unbounded
    /// points are errors.
    #[test]
    fn the_grid_is_bounded_by_the_depth() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(29);
        for depth in 4..=9 {
            let q = 1usize << (depth - 2);
            for case in 0..60 {
                let scale = [1e-12, 1e-3, 0.1, 1.0, 1e6, 1e12][case % 6];
                let far = [0.0, 1.0, 1e12][case / 6 % 3];
                let centre: [f64; 3] = [0, 1, 2].map(|_| rng.gen_range(-1.0..1.0) * far);
                let mut ext: [f64; 3] = [0, 1, 2].map(|_| rng.gen_range(0.1..1.0) * scale);
                match case % 4 {
                    0 => ext[2] = 0.0,
                    1 => ext[..2].fill(0.0),
                    2 => ext[1] *= 1e-6,
                    _ => {}
                }
                let lo = [0, 1, 2].map(|a| centre[a] - 0.5 * ext[a]);
                let hi = [0, 1, 2].map(|a| centre[a] + 0.5 * ext[a]);
                let lay = layout(lo, hi, depth, 0.0);
                if (0..3).all(|a| hi[a] == lo[a]) {
                    assert!(matches!(lay, Err(ReconError::Degenerate(_))));
                    continue;
                }
                let lay = lay.unwrap_or_else(|e| panic!("{e}"));
                assert_eq!(lay.depth, depth);
                for a in 0..3 {
                    let d = lay.dims[a];
                    assert!((9..=(1 << depth) + 1).contains(&d), "{depth} {case}: {d}");
                    assert_eq!((d - 1) % q, 0, "{depth} {case}: {d}");
                    let slack = 1e-12 * (lo[a].abs() + hi[a].abs()) + 1e-9 * lay.h;
                    let m = lay.margin as f64 * lay.h;
                    assert!(
                        lay.origin[a] + m <= lo[a] + slack,
                        "{depth} {case} axis {a}"
                    );
                    assert!(
                        lay.origin[a] + (d - 1) as f64 * lay.h - m >= hi[a] - slack,
                        "{depth} {case} axis {a}"
                    );
                }
            }
        }
        let same = layout([1.0; 3], [1.0; 3], 7, 0.0);
        assert!(matches!(same, Err(ReconError::Degenerate(_))));
        let unbounded = layout([-1e308; 3], [1e308; 3], 7, 0.0);
        assert!(matches!(unbounded, Err(ReconError::Degenerate(_))));
        let subnormal = layout([0.0; 3], [1e-160, 0.0, 0.0], 7, 0.0);
        assert!(matches!(subnormal, Err(ReconError::Degenerate(_))));
    }

    #[test]
    fn rejects_bad_input() {
        let (p, n) = sphere(100, 1.0);
        assert!(matches!(
            poisson_surface(&p[..5], &n[..5], &PoissonOptions::default()),
            Err(ReconError::TooFewPoints { .. })
        ));
        assert!(poisson_surface(&p, &n[..50], &PoissonOptions::default()).is_err());
        let same = vec![[1.0, 2.0, 3.0]; 20];
        assert!(matches!(
            poisson_surface(&same, &same, &PoissonOptions::default()),
            Err(ReconError::Degenerate(_))
        ));
        let deep = PoissonOptions {
            depth: 12,
            ..PoissonOptions::default()
        };
        assert!(poisson_surface(&p, &n, &deep).is_err());
    }
}
