//! [`ScalarGrid`]: a scalar field sampled on the nodes of a regular grid (the Poisson
//! indicator function), with trilinear interpolation between nodes.

/// Values at the nodes `origin + spacing·(i, j, k)`, `0 ≤ i < dims[0]` etc., stored with
/// `i` fastest: index `i + dims[0]·(j + dims[1]·k)`.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarGrid {
    /// Position of node (0, 0, 0) (m).
    pub origin: [f64; 3],
    /// Distance between neighbouring nodes (m).
    pub spacing: f64,
    /// Number of nodes along x, y, z (each at least 2).
    pub dims: [usize; 3],
    /// One value per node (`dims[0]·dims[1]·dims[2]` of them).
    pub values: Vec<f64>,
}

/// Trilinear weights of the 8 corners of a cell, corner `c` at offset
/// `(c & 1, (c >> 1) & 1, c >> 2)`, for fractional position `f` in the cell.
pub(crate) fn trilinear_weights(f: [f64; 3]) -> [f64; 8] {
    let mut w = [0.0; 8];
    for (c, wc) in w.iter_mut().enumerate() {
        let wx = if c & 1 == 0 { 1.0 - f[0] } else { f[0] };
        let wy = if c & 2 == 0 { 1.0 - f[1] } else { f[1] };
        let wz = if c & 4 == 0 { 1.0 - f[2] } else { f[2] };
        *wc = wx * wy * wz;
    }
    w
}

/// The cell containing grid-unit position `u` (clamped into the grid of `dims` nodes) as
/// (index of its lowest node per axis, fractional position in it, clamped to [0, 1]).
pub(crate) fn locate(u: [f64; 3], dims: [usize; 3]) -> ([usize; 3], [f64; 3]) {
    let mut base = [0usize; 3];
    let mut frac = [0.0; 3];
    for a in 0..3 {
        let max_base = dims[a].saturating_sub(2);
        let fl = u[a].floor();
        let b = if fl.is_nan() || fl < 0.0 {
            0
        } else if fl >= max_base as f64 {
            max_base
        } else {
            fl as usize
        };
        base[a] = b;
        frac[a] = (u[a] - b as f64).clamp(0.0, 1.0);
    }
    (base, frac)
}

/// Offsets of the 8 corners of a cell in a node array of `dims`.
pub(crate) fn corner_offsets(dims: [usize; 3]) -> [usize; 8] {
    let sx = 1;
    let sy = dims[0];
    let sz = dims[0] * dims[1];
    let mut o = [0usize; 8];
    for (c, oc) in o.iter_mut().enumerate() {
        *oc = (c & 1) * sx + ((c >> 1) & 1) * sy + (c >> 2) * sz;
    }
    o
}

/// Weights along one axis of a tent kernel of half-width `s` (at least 1; 1 gives linear
/// interpolation) centred at grid-unit position `u`, on the nodes `lo..=hi`. Fills `out`
/// with the weights of consecutive nodes, normalised to sum 1, and returns the first
/// node. A centre outside the range gets the nearest node with weight 1.
pub(crate) fn tent_axis(u: f64, s: f64, lo: usize, hi: usize, out: &mut Vec<f64>) -> usize {
    out.clear();
    let s = if s >= 1.0 { s } else { 1.0 };
    let (lof, hif) = (lo as f64, hi as f64);
    let first = ((u - s).floor() + 1.0).clamp(lof, hif + 1.0);
    let last = ((u + s).ceil() - 1.0).clamp(lof - 1.0, hif);
    let mut sum = 0.0;
    if first <= last && u.is_finite() {
        let mut i = first;
        while i <= last {
            let w = (1.0 - (i - u).abs() / s).max(0.0);
            out.push(w);
            sum += w;
            i += 1.0;
        }
    }
    if !(sum > 0.0) {
        out.clear();
        out.push(1.0);
        let c = if u.is_finite() {
            u.round().clamp(lof, hif)
        } else {
            lof
        };
        return c as usize;
    }
    for w in out.iter_mut() {
        *w /= sum;
    }
    first as usize
}

impl ScalarGrid {
    /// Linear index of node `(i, j, k)`.
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }

    /// Position of node `(i, j, k)`.
    pub fn node_position(&self, i: usize, j: usize, k: usize) -> [f64; 3] {
        [
            self.origin[0] + self.spacing * i as f64,
            self.origin[1] + self.spacing * j as f64,
            self.origin[2] + self.spacing * k as f64,
        ]
    }

    /// Trilinear interpolation at `p`; `None` outside the grid (or if the grid is
    /// malformed).
    pub fn sample(&self, p: [f64; 3]) -> Option<f64> {
        let n = self.dims[0]
            .checked_mul(self.dims[1])?
            .checked_mul(self.dims[2])?;
        if self.dims.iter().any(|&d| d < 2) || self.values.len() != n {
            return None;
        }
        let mut u = [0.0; 3];
        for a in 0..3 {
            u[a] = (p[a] - self.origin[a]) / self.spacing;
            if !(u[a] >= 0.0 && u[a] <= (self.dims[a] - 1) as f64) {
                return None;
            }
        }
        let (base, frac) = locate(u, self.dims);
        let w = trilinear_weights(frac);
        let o = corner_offsets(self.dims);
        let b = self.index(base[0], base[1], base[2]);
        Some((0..8).map(|c| w[c] * self.values[b + o[c]]).sum())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trilinear_reproduces_linear_fields() {
        let dims = [4, 3, 5];
        let mut g = ScalarGrid {
            origin: [1.0, -1.0, 0.5],
            spacing: 0.5,
            dims,
            values: vec![0.0; 60],
        };
        for k in 0..5 {
            for j in 0..3 {
                for i in 0..4 {
                    let p = g.node_position(i, j, k);
                    let idx = g.index(i, j, k);
                    g.values[idx] = 2.0 * p[0] - p[1] + 3.0 * p[2];
                }
            }
        }
        let p = [1.7, -0.2, 1.9];
        let want = 2.0 * p[0] - p[1] + 3.0 * p[2];
        assert!((g.sample(p).unwrap_or(f64::NAN) - want).abs() < 1e-12);
        assert!(g.sample([0.0, 0.0, 0.0]).is_none());
        // The far corner is inside.
        assert!(g.sample(g.node_position(3, 2, 4)).is_some());
        assert!((trilinear_weights([0.3, 0.6, 0.1]).iter().sum::<f64>() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn tent_weights() {
        let mut w = Vec::new();
        // Half-width 1 is linear interpolation.
        assert_eq!(tent_axis(3.25, 1.0, 0, 10, &mut w), 3);
        assert_eq!(w, vec![0.75, 0.25]);
        assert_eq!(tent_axis(3.0, 1.0, 0, 10, &mut w), 3);
        assert_eq!(w, vec![1.0]);
        // Wider: symmetric, normalised, mean at the centre.
        let first = tent_axis(5.5, 3.0, 0, 10, &mut w);
        assert_eq!((first, w.len()), (3, 6));
        let mean: f64 = w
            .iter()
            .enumerate()
            .map(|(i, x)| (first + i) as f64 * x)
            .sum();
        assert!((mean - 5.5).abs() < 1e-12 && (w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // Clipped at the range, and outside it.
        assert_eq!(tent_axis(1.0, 3.0, 1, 10, &mut w), 1);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert_eq!(tent_axis(-5.0, 1.0, 1, 10, &mut w), 1);
        assert_eq!(w, vec![1.0]);
        assert_eq!(tent_axis(f64::NAN, 1.0, 1, 10, &mut w), 1);
    }
}
