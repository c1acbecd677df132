//! Iso-surface extraction by marching tetrahedra: every grid cell is split into the six
//! tetrahedra of its Kuhn (Freudenthal) triangulation, which is consistent across cells,
//! and the piecewise-linear level set is emitted tetrahedron by tetrahedron.
//!
//! Unlike marching cubes there are no ambiguous cases: when the field is below the iso
//! value on the grid boundary the result is always a closed, edge-manifold mesh (every
//! edge shared by exactly two faces). Nodes with value `> iso` are inside; faces are
//! counter-clockwise seen from outside (towards lower values). Vertices are keyed by grid
//! edge and created in scan order, so the output is deterministic.
use super::grid::ScalarGrid;
use crate::model::mesh::TriMesh;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// A multiplicative hasher for the `u64` edge keys (lookup only; iteration order is never
/// used).
#[derive(Default)]
struct EdgeHasher(u64);

impl Hasher for EdgeHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x100_0000_01b3);
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (x ^ (x >> 29)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

/// The six Kuhn tetrahedra of a cell, as corner numbers (`c = dx + 2·dy + 4·dz`), each
/// listed with positive orientation.
pub(crate) const KUHN_TETS: [[usize; 4]; 6] = [
    [0, 1, 3, 7],
    [0, 5, 1, 7],
    [0, 3, 2, 7],
    [0, 2, 6, 7],
    [0, 4, 5, 7],
    [0, 6, 4, 7],
];

/// For a lone vertex `i` (inside or outside): the even permutation `(i, j, k, l)`.
const LONE: [[usize; 4]; 4] = [[0, 1, 2, 3], [1, 2, 0, 3], [2, 0, 1, 3], [3, 0, 2, 1]];

/// For two inside vertices `{i, j}`: the even permutation `(i, j, k, l)`, indexed by the
/// inside mask.
fn pair_perm(mask: u8) -> [usize; 4] {
    match mask {
        0b0011 => [0, 1, 2, 3],
        0b0101 => [0, 2, 3, 1],
        0b1001 => [0, 3, 1, 2],
        0b0110 => [1, 2, 0, 3],
        0b1010 => [1, 3, 2, 0],
        _ => [2, 3, 0, 1], // 0b1100
    }
}

struct Extractor<'a> {
    grid: &'a ScalarGrid,
    iso: f64,
    mesh: TriMesh,
    edges: HashMap<u64, u32, BuildHasherDefault<EdgeHasher>>,
}

impl Extractor<'_> {
    /// The vertex on the grid edge between nodes `a` and `b` (linear indices with local
    /// corner numbers `ca`, `cb` of the same cell).
    fn vertex(&mut self, a: (usize, usize), b: (usize, usize)) -> u32 {
        let (lo, hi) = if a.0 < b.0 { (a, b) } else { (b, a) };
        // Corners of one Kuhn tetrahedron are comparable: hi's offset bits contain lo's.
        let dir = (hi.1 ^ lo.1) as u64;
        let key = lo.0 as u64 * 8 + dir;
        if let Some(&v) = self.edges.get(&key) {
            return v;
        }
        let g = self.grid;
        let (fl, fh) = (g.values[lo.0], g.values[hi.0]);
        let t = ((self.iso - fl) / (fh - fl)).clamp(0.0, 1.0);
        let t = if t.is_nan() { 0.5 } else { t };
        let pl = position(g, lo.0);
        let ph = position(g, hi.0);
        let p = [
            pl[0] + t * (ph[0] - pl[0]),
            pl[1] + t * (ph[1] - pl[1]),
            pl[2] + t * (ph[2] - pl[2]),
        ];
        let id = self.mesh.vertices.len() as u32;
        self.mesh.vertices.push(p);
        self.edges.insert(key, id);
        id
    }

    fn tet(&mut self, nodes: [(usize, usize); 4]) {
        let inside: [bool; 4] = nodes.map(|(n, _)| self.grid.values[n] > self.iso);
        let mask = inside
            .iter()
            .enumerate()
            .fold(0u8, |m, (q, &i)| m | ((i as u8) << q));
        match mask.count_ones() {
            1 | 3 => {
                let lone_inside = mask.count_ones() == 1;
                let lone = (0..4).find(|&q| inside[q] == lone_inside).unwrap_or(0);
                let [i, j, k, l] = LONE[lone];
                let a = self.vertex(nodes[i], nodes[j]);
                let b = self.vertex(nodes[i], nodes[k]);
                let c = self.vertex(nodes[i], nodes[l]);
                if lone_inside {
                    self.mesh.faces.push([a, b, c]);
                } else {
                    self.mesh.faces.push([a, c, b]);
                }
            }
            2 => {
                let [i, j, k, l] = pair_perm(mask);
                // Quad (ik, il, jl, jk), counter-clockwise seen from outside.
                let ik = self.vertex(nodes[i], nodes[k]);
                let il = self.vertex(nodes[i], nodes[l]);
                let jl = self.vertex(nodes[j], nodes[l]);
                let jk = self.vertex(nodes[j], nodes[k]);
                let v = &self.mesh.vertices;
                let d2 = |a: u32, b: u32| {
                    let (p, q) = (v[a as usize], v[b as usize]);
                    (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)
                };
                // Split along the shorter diagonal.
                if d2(il, jk) < d2(ik, jl) {
                    self.mesh.faces.push([il, jl, jk]);
                    self.mesh.faces.push([jk, ik, il]);
                } else {
                    self.mesh.faces.push([ik, il, jl]);
                    self.mesh.faces.push([ik, jl, jk]);
                }
            }
            _ => {}
        }
    }
}

fn position(g: &ScalarGrid, n: usize) -> [f64; 3] {
    let i = n % g.dims[0];
    let j = (n / g.dims[0]) % g.dims[1];
    let k = n / (g.dims[0] * g.dims[1]);
    g.node_position(i, j, k)
}

/// The level set `value = iso` of `grid` as a triangle mesh (see the module doc).
/// A malformed grid (fewer than 2 nodes along an axis, or a value count not matching
/// `dims`) gives an empty mesh.
pub fn marching_tetrahedra(grid: &ScalarGrid, iso: f64) -> TriMesh {
    let [nx, ny, nz] = grid.dims;
    let count = nx.checked_mul(ny).and_then(|n| n.checked_mul(nz));
    if grid.dims.iter().any(|&d| d < 2) || count != Some(grid.values.len()) {
        return TriMesh::default();
    }
    let mut ex = Extractor {
        grid,
        iso,
        mesh: TriMesh::default(),
        edges: HashMap::default(),
    };
    let offsets = super::grid::corner_offsets(grid.dims);
    for k in 0..nz - 1 {
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                let base = i + nx * (j + ny * k);
                let mut any_in = false;
                let mut any_out = false;
                for o in offsets {
                    if grid.values[base + o] > iso {
                        any_in = true;
                    } else {
                        any_out = true;
                    }
                }
                if !(any_in && any_out) {
                    continue;
                }
                for tet in KUHN_TETS {
                    ex.tet(tet.map(|c| (base + offsets[c], c)));
                }
            }
        }
    }
    ex.mesh
}

#[cfg(test)]
mod tests {
    use super::super::topology::edge_report;
    use super::*;

    fn corner(c: usize) -> [f64; 3] {
        [(c & 1) as f64, ((c >> 1) & 1) as f64, (c >> 2) as f64]
    }

    #[test]
    fn kuhn_tets_fill_the_cube_positively() {
        let mut vol = 0.0;
        for t in KUHN_TETS {
            let [a, b, c, d] = t.map(corner);
            let e = |p: [f64; 3]| [p[0] - a[0], p[1] - a[1], p[2] - a[2]];
            let (u, v, w) = (e(b), e(c), e(d));
            let det = u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0])
                + u[2] * (v[0] * w[1] - v[1] * w[0]);
            assert!(det > 0.0, "{t:?}");
            vol += det / 6.0;
            // Every pair of corners is comparable (bitwise subset).
            for x in t {
                for y in t {
                    assert!(x & y == x || x & y == y);
                }
            }
        }
        assert!((vol - 1.0).abs() < 1e-12);
    }

    fn ball_grid(n: usize, r: f64) -> ScalarGrid {
        let h = 1.0 / (n - 1) as f64;
        let mut values = Vec::with_capacity(n * n * n);
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let p = [i as f64 * h - 0.5, j as f64 * h - 0.5, k as f64 * h - 0.5];
                    values.push(r - (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt());
                }
            }
        }
        ScalarGrid {
            origin: [-0.5; 3],
            spacing: h,
            dims: [n; 3],
            values,
        }
    }

    #[test]
    fn ball_is_closed_outward_and_accurate() {
        let r = 0.3;
        let m = marching_tetrahedra(&ball_grid(33, r), 0.0);
        let rep = edge_report(&m);
        assert!(rep.is_closed(), "{rep:?}");
        let vol = m.signed_volume();
        let want = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        assert!((vol - want).abs() < 0.02 * want, "{vol} vs {want}");
        for p in &m.vertices {
            let d = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            assert!((d - r).abs() < 2e-3);
        }
        // Same input, same output.
        assert_eq!(m, marching_tetrahedra(&ball_grid(33, r), 0.0));
    }

    #[test]
    fn nodes_exactly_at_iso_keep_the_mesh_closed() {
        // Values quantised so that many nodes sit exactly on the iso value.
        let mut g = ball_grid(21, 0.3);
        for x in &mut g.values {
            *x = (*x * 20.0).round() / 20.0;
        }
        let m = marching_tetrahedra(&g, 0.0);
        assert!(!m.faces.is_empty());
        assert!(edge_report(&m).is_closed());
        assert!(m.signed_volume() > 0.0);
    }

    #[test]
    fn malformed_grid_gives_empty_mesh() {
        let g = ScalarGrid {
            origin: [0.0; 3],
            spacing: 1.0,
            dims: [3, 3, 3],
            values: vec![1.0; 5],
        };
        assert!(marching_tetrahedra(&g, 0.0).faces.is_empty());
    }
}
