//! [`PointIndex`]: a static k-d tree over 3-D points (a thin wrapper over `kiddo`'s
//! immutable tree) for nearest, k-nearest and radius queries, returning plain distances
//! (not squared) and results in a deterministic order.
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use kiddo::SquaredEuclidean;
use std::num::NonZeroUsize;

/// A k-d tree over a fixed set of points; queries return indices into that set.
///
/// Built with `kiddo`'s immutable tree, which copes with many points sharing a
/// coordinate (grid-like or duplicated data). Points with a non-finite coordinate are
/// left out of the index (never returned); a non-finite query finds nothing.
pub struct PointIndex {
    tree: ImmutableKdTree<f64, u64, 3, 32>,
    len: usize,
    /// Original index of each indexed point, when some points were left out.
    map: Option<Vec<usize>>,
}

impl std::fmt::Debug for PointIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PointIndex")
            .field("len", &self.len)
            .finish()
    }
}

/// Sorts `(index, distance)` pairs by distance, ties by index.
fn sort_pairs(v: &mut [(usize, f64)]) {
    v.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
}

impl PointIndex {
    /// Builds the tree over `points`.
    pub fn new(points: &[[f64; 3]]) -> Self {
        let finite = |p: &[f64; 3]| p.iter().all(|c| c.is_finite());
        if points.iter().all(finite) {
            return PointIndex {
                tree: ImmutableKdTree::new_from_slice(points),
                len: points.len(),
                map: None,
            };
        }
        let map: Vec<usize> = (0..points.len()).filter(|&i| finite(&points[i])).collect();
        let kept: Vec<[f64; 3]> = map.iter().map(|&i| points[i]).collect();
        PointIndex {
            tree: ImmutableKdTree::new_from_slice(&kept),
            len: kept.len(),
            map: Some(map),
        }
    }

    fn original(&self, item: u64) -> usize {
        let i = item as usize;
        match &self.map {
            Some(m) => m.get(i).copied().unwrap_or(i),
            None => i,
        }
    }

    fn usable(&self, q: &[f64; 3]) -> bool {
        self.len > 0 && q.iter().all(|c| c.is_finite())
    }

    /// Number of indexed (finite) points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the index holds no point.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The nearest point to `q` as `(index, distance)`, or `None` if the index is empty.
    pub fn nearest(&self, q: &[f64; 3]) -> Option<(usize, f64)> {
        if !self.usable(q) {
            return None;
        }
        let nn = self.tree.nearest_one::<SquaredEuclidean>(q);
        Some((self.original(nn.item), nn.distance.max(0.0).sqrt()))
    }

    /// The `k` nearest points to `q` (fewer if the index holds fewer), as
    /// `(index, distance)` sorted by distance, ties by index.
    pub fn k_nearest(&self, q: &[f64; 3], k: usize) -> Vec<(usize, f64)> {
        let Some(k) = NonZeroUsize::new(k.min(self.len)) else {
            return Vec::new();
        };
        if !self.usable(q) {
            return Vec::new();
        }
        let mut v: Vec<(usize, f64)> = self
            .tree
            .nearest_n::<SquaredEuclidean>(q, k)
            .into_iter()
            .map(|nn| (self.original(nn.item), nn.distance.max(0.0).sqrt()))
            .collect();
        sort_pairs(&mut v);
        v
    }

    /// All points within `radius` of `q` (inclusive), as `(index, distance)` sorted by
    /// distance, ties by index.
    pub fn within(&self, q: &[f64; 3], radius: f64) -> Vec<(usize, f64)> {
        let mut v = self.within_unsorted(q, radius);
        sort_pairs(&mut v);
        v
    }

    /// All points within `radius` of `q` (inclusive), in no particular (but
    /// deterministic) order; cheaper than [`PointIndex::within`].
    pub fn within_unsorted(&self, q: &[f64; 3], radius: f64) -> Vec<(usize, f64)> {
        if !self.usable(q) || !(radius >= 0.0) {
            return Vec::new();
        }
        self.tree
            .within_unsorted::<SquaredEuclidean>(q, radius * radius)
            .into_iter()
            .map(|nn| (self.original(nn.item), nn.distance.max(0.0).sqrt()))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute_knn(pts: &[[f64; 3]], q: &[f64; 3], k: usize) -> Vec<(usize, f64)> {
        let mut v: Vec<(usize, f64)> = pts
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let d =
                    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
                (i, d)
            })
            .collect();
        sort_pairs(&mut v);
        v.truncate(k);
        v
    }

    #[test]
    fn matches_brute_force() {
        let pts: Vec<[f64; 3]> = (0..500)
            .map(|i| {
                let t = i as f64;
                [(t * 0.37).sin(), (t * 0.11).cos(), (t * 0.07).sin() * 0.5]
            })
            .collect();
        let idx = PointIndex::new(&pts);
        for q in [[0.1, 0.2, 0.0], [1.5, -1.0, 0.3], [0.0, 0.0, 0.0]] {
            let got = idx.k_nearest(&q, 7);
            let want = brute_knn(&pts, &q, 7);
            assert_eq!(got.len(), 7);
            for (g, w) in got.iter().zip(&want) {
                assert!((g.1 - w.1).abs() < 1e-12);
            }
            let (i, d) = idx.nearest(&q).unwrap_or((usize::MAX, 0.0));
            assert!((d - want[0].1).abs() < 1e-12, "{i}");
            let r = want[4].1 * (1.0 + 1e-12);
            let inside = idx.within(&q, r);
            assert_eq!(inside.len(), 5);
        }
    }

    #[test]
    fn copes_with_duplicates_and_planes() {
        // Many identical coordinates on an axis: the mutable kiddo tree would panic here.
        let mut pts = vec![[0.0, 0.0, 0.0]; 200];
        pts.extend((0..400).map(|i| [(i % 20) as f64, (i / 20) as f64, 0.0]));
        let idx = PointIndex::new(&pts);
        let nn = idx.k_nearest(&[0.0, 0.0, 0.0], 10);
        assert!(nn.iter().all(|x| x.1 == 0.0));
        assert_eq!(idx.within(&[5.0, 5.0, 0.0], 1.0).len(), 5);
        // Non-finite points are skipped, non-finite queries find nothing.
        let mut odd = pts.clone();
        odd[0] = [f64::NAN, 0.0, 0.0];
        odd[300] = [f64::INFINITY, 1.0, 0.0];
        let idx = PointIndex::new(&odd);
        assert_eq!(idx.len(), odd.len() - 2);
        let nn = idx.k_nearest(&[1.0, 0.0, 0.0], 3);
        assert!(nn.iter().all(|&(i, _)| i != 0 && i != 300));
        assert_eq!(nn[0], (201, 0.0));
        assert!(idx.nearest(&[f64::NAN, 0.0, 0.0]).is_none());
        assert!(idx.within(&[0.0, f64::INFINITY, 0.0], 1.0).is_empty());
        let empty = PointIndex::new(&[]);
        assert!(empty.nearest(&[0.0; 3]).is_none());
        assert!(empty.k_nearest(&[0.0; 3], 3).is_empty());
    }
}
