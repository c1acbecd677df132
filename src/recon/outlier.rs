//! Statistical outlier removal: a point is dropped when its mean distance to its `k`
//! nearest neighbours exceeds the cloud's average of that quantity by more than
//! `std_ratio` standard deviations (stray contacts, sensor glitches).
use super::cloud::PointCloud;
use super::error::ReconError;
use super::knn::PointIndex;
use serde::{Deserialize, Serialize};

/// Options of [`remove_outliers`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutlierOptions {
    /// Whether to remove outliers at all (default `true`).
    pub enabled: bool,
    /// Neighbours per point for the mean distance (default 8, at least 1).
    pub k: usize,
    /// Threshold in standard deviations above the mean (default 3.0, > 0; 2.0 drops
    /// about 5 % of the points of a clean, voxel-sampled surface).
    pub std_ratio: f64,
}

impl Default for OutlierOptions {
    fn default() -> Self {
        OutlierOptions {
            enabled: true,
            k: 8,
            std_ratio: 3.0,
        }
    }
}

impl OutlierOptions {
    fn check(&self) -> Result<(), ReconError> {
        if self.k == 0 {
            return Err(ReconError::option("outliers.k", "must be at least 1"));
        }
        super::error::check_positive("outliers.std_ratio", self.std_ratio)
    }
}

/// For each point, its mean distance to its `k` nearest other points. Points with fewer
/// than `k` others use all of them; a single point gets 0.
pub fn mean_neighbour_distances(points: &[[f64; 3]], k: usize) -> Vec<f64> {
    let index = PointIndex::new(points);
    points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let nn = index.k_nearest(p, k + 1);
            // Drop the point itself (or, among exact duplicates, the farthest entry).
            let mut sum = 0.0;
            let mut n = 0usize;
            let mut skipped = false;
            for &(j, d) in &nn {
                if !skipped && j == i {
                    skipped = true;
                    continue;
                }
                if n < k {
                    sum += d;
                    n += 1;
                }
            }
            if n == 0 {
                0.0
            } else {
                sum / n as f64
            }
        })
        .collect()
}

/// Which points to keep (`true`) under `opts`; all of them if outlier removal is
/// disabled or the cloud has no more than `k` points.
pub fn outlier_mask(points: &[[f64; 3]], opts: &OutlierOptions) -> Result<Vec<bool>, ReconError> {
    opts.check()?;
    super::cloud::check_finite("outlier removal", points)?;
    if !opts.enabled || points.len() <= opts.k {
        return Ok(vec![true; points.len()]);
    }
    let d = mean_neighbour_distances(points, opts.k);
    let n = d.len() as f64;
    let mean = d.iter().sum::<f64>() / n;
    let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
    let limit = mean + opts.std_ratio * var.sqrt();
    Ok(d.iter().map(|&x| x <= limit).collect())
}

/// The cloud without its statistical outliers (normals and times follow their points;
/// order is kept).
pub fn remove_outliers(
    cloud: &PointCloud,
    opts: &OutlierOptions,
) -> Result<PointCloud, ReconError> {
    cloud.validate()?;
    let keep = outlier_mask(&cloud.points, opts)?;
    Ok(cloud.filter(&keep))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drops_isolated_points_only() {
        // A 20×20 grid at 1 mm plus three far-away strays.
        let mut pts: Vec<[f64; 3]> = (0..400)
            .map(|i| [(i % 20) as f64 * 1e-3, (i / 20) as f64 * 1e-3, 0.0])
            .collect();
        pts.push([0.05, 0.05, 0.05]);
        pts.push([-0.04, 0.01, 0.02]);
        pts.push([0.01, 0.01, 0.03]);
        let mut cloud = PointCloud::new(pts);
        cloud.times = Some((0..403).map(|i| i as f64).collect());
        let out = remove_outliers(&cloud, &OutlierOptions::default()).unwrap_or_default();
        assert_eq!(out.len(), 400);
        assert!(out.points.iter().all(|p| p[2] == 0.0));
        assert_eq!(out.times.as_ref().map(|t| t[399]), Some(399.0));
    }

    #[test]
    fn disabled_small_and_invalid() {
        // Disabled: everything stays, however far.
        let mut pts: Vec<[f64; 3]> = (0..100).map(|i| [i as f64 * 1e-3, 0.0, 0.0]).collect();
        pts.push([1.0, 1.0, 1.0]);
        let off = OutlierOptions {
            enabled: false,
            ..OutlierOptions::default()
        };
        assert!(outlier_mask(&pts, &off)
            .unwrap_or_default()
            .iter()
            .all(|&k| k));
        assert!(!outlier_mask(&pts, &OutlierOptions::default()).unwrap_or_default()[100]);
        let few = vec![[0.0; 3], [100.0, 0.0, 0.0]];
        assert_eq!(
            outlier_mask(&few, &OutlierOptions::default()).unwrap_or_default(),
            vec![true, true]
        );
        let bad = OutlierOptions {
            k: 0,
            ..OutlierOptions::default()
        };
        assert!(outlier_mask(&few, &bad).is_err());
    }

    #[test]
    fn mean_distance_excludes_self() {
        let pts = vec![[0.0; 3], [1.0, 0.0, 0.0], [3.0, 0.0, 0.0]];
        let d = mean_neighbour_distances(&pts, 1);
        assert_eq!(d, vec![1.0, 1.0, 2.0]);
    }
}
