//! Voxel down-sampling: one point per occupied voxel of a regular grid, the average of the
//! points that fall in it. Deterministic: the output is sorted by voxel key and each
//! voxel's points are combined in input order.
use super::cloud::PointCloud;
use super::error::ReconError;
use serde::{Deserialize, Serialize};

/// Options of [`voxel_downsample`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VoxelOptions {
    /// Whether to down-sample at all (default `true`).
    pub enabled: bool,
    /// Voxel edge (m), default 0.001 (1 mm): tactile data is denser than a surface of a
    /// few centimetres needs, and the Poisson grid is about that fine.
    pub voxel_size: f64,
}

impl Default for VoxelOptions {
    fn default() -> Self {
        VoxelOptions {
            enabled: true,
            voxel_size: 0.001,
        }
    }
}

/// Coordinates whose voxel index would exceed this are rejected (keys stay exact).
const MAX_KEY: f64 = 9.0e15;

/// Replaces the points of each occupied voxel (edge `opts.voxel_size`, voxels aligned on
/// the origin) by their mean. Normals are averaged and re-normalised (if they cancel
/// out, the first one in the voxel is kept); the time of a voxel is the earliest of its
/// points (when the surface there was first reached). The output is sorted by voxel
/// index (x, then y, then z). With `enabled == false` the cloud is returned unchanged.
pub fn voxel_downsample(cloud: &PointCloud, opts: &VoxelOptions) -> Result<PointCloud, ReconError> {
    cloud.validate()?;
    if !opts.enabled {
        return Ok(cloud.clone());
    }
    super::error::check_positive("voxel.voxel_size", opts.voxel_size)?;
    let s = opts.voxel_size;
    let mut keyed: Vec<([i64; 3], usize)> = Vec::with_capacity(cloud.len());
    for (i, p) in cloud.points.iter().enumerate() {
        let mut key = [0i64; 3];
        for a in 0..3 {
            let k = (p[a] / s).floor();
            if !(k.abs() < MAX_KEY) {
                return Err(ReconError::option(
                    "voxel.voxel_size",
                    format!("{s} m is too small for point {i} at {:?}", p),
                ));
            }
            key[a] = k as i64;
        }
        keyed.push((key, i));
    }
    keyed.sort_unstable();

    let mut out = PointCloud {
        points: Vec::new(),
        normals: cloud.normals.as_ref().map(|_| Vec::new()),
        times: cloud.times.as_ref().map(|_| Vec::new()),
    };
    let mut start = 0;
    while start < keyed.len() {
        let key = keyed[start].0;
        let mut end = start + 1;
        while end < keyed.len() && keyed[end].0 == key {
            end += 1;
        }
        let group = &keyed[start..end];
        let n = group.len() as f64;
        let mut sum = [0.0; 3];
        for &(_, i) in group {
            for (s, c) in sum.iter_mut().zip(cloud.points[i]) {
                *s += c;
            }
        }
        out.points.push(sum.map(|c| c / n));
        if let (Some(src), Some(dst)) = (&cloud.normals, &mut out.normals) {
            let mut m = [0.0; 3];
            for &(_, i) in group {
                for (s, c) in m.iter_mut().zip(src[i]) {
                    *s += c;
                }
            }
            let len = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
            if len > 1e-12 {
                dst.push(m.map(|c| c / len));
            } else {
                dst.push(src[group[0].1]);
            }
        }
        if let (Some(src), Some(dst)) = (&cloud.times, &mut out.times) {
            let t = group
                .iter()
                .map(|&(_, i)| src[i])
                .fold(f64::INFINITY, f64::min);
            dst.push(t);
        }
        start = end;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts(s: f64) -> VoxelOptions {
        VoxelOptions {
            enabled: true,
            voxel_size: s,
        }
    }

    #[test]
    fn averages_per_voxel_sorted_by_key() {
        let mut c = PointCloud::new(vec![
            [1.2, 0.1, 0.1],  // voxel (1,0,0)
            [0.1, 0.1, 0.1],  // voxel (0,0,0)
            [0.3, 0.5, 0.9],  // voxel (0,0,0)
            [-0.5, 0.5, 0.5], // voxel (-1,0,0)
            [1.8, 0.9, 0.3],  // voxel (1,0,0)
        ]);
        c.times = Some(vec![4.0, 3.0, 1.0, 2.0, 0.5]);
        c.normals = Some(vec![
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, -1.0],
            [0.0, 0.0, 1.0],
        ]);
        let d = voxel_downsample(&c, &opts(1.0)).unwrap_or_default();
        assert_eq!(d.len(), 3);
        let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12);
        assert!(close(d.points[0], [-0.5, 0.5, 0.5]));
        assert!(close(d.points[1], [0.2, 0.3, 0.5]));
        assert!(close(d.points[2], [1.5, 0.5, 0.2]));
        assert_eq!(d.times, Some(vec![2.0, 1.0, 0.5]));
        let n = d.normals.unwrap_or_default();
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!(close(n[1], [h, h, 0.0]));
        assert!(close(n[2], [0.0, 0.0, 1.0]));
    }

    #[test]
    fn grid_of_points_counts() {
        // 10×10×10 points at 1 mm spacing, voxels of 2 mm → 5×5×5 voxels of 8 points.
        let pts: Vec<[f64; 3]> = (0..1000)
            .map(|i| {
                [
                    (i % 10) as f64 * 1e-3 + 2e-4,
                    ((i / 10) % 10) as f64 * 1e-3 + 2e-4,
                    (i / 100) as f64 * 1e-3 + 2e-4,
                ]
            })
            .collect();
        let d = voxel_downsample(&PointCloud::new(pts.clone()), &opts(2e-3)).unwrap_or_default();
        assert_eq!(d.len(), 125);
        // Each output is the centre of a 2×2×2 block: 0.7 mm into the voxel.
        assert!((d.points[0][0] - 0.7e-3).abs() < 1e-12);
        // Same input, same output; disabled returns the input.
        let e = voxel_downsample(&PointCloud::new(pts.clone()), &opts(2e-3)).unwrap_or_default();
        assert_eq!(d, e);
        let off = VoxelOptions {
            enabled: false,
            ..opts(2e-3)
        };
        assert_eq!(
            voxel_downsample(&PointCloud::new(pts.clone()), &off)
                .unwrap_or_default()
                .len(),
            1000
        );
    }

    #[test]
    fn rejects_bad_sizes() {
        let c = PointCloud::new(vec![[1.0e3, 0.0, 0.0]]);
        assert!(voxel_downsample(&c, &opts(0.0)).is_err());
        assert!(voxel_downsample(&c, &opts(f64::NAN)).is_err());
        assert!(voxel_downsample(&c, &opts(1e-14)).is_err());
        assert!(voxel_downsample(&PointCloud::default(), &opts(1.0))
            .map(|c| c.is_empty())
            .unwrap_or(false));
    }
}
