//! [`PointCloud`]: the input of reconstruction and coverage, positions with optional
//! per-point normals (e.g. the logged contact normals) and optional per-point times.
use super::error::ReconError;
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// A set of points (m), optionally with a unit normal and a time (s) per point.
///
/// When present, `normals` and `times` have one entry per point ([`PointCloud::validate`]
/// checks it). Normals are expected to point out of the object; a zero normal means
/// "unknown".
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PointCloud {
    /// Positions (m).
    pub points: Vec<[f64; 3]>,
    /// One normal per point, if known.
    pub normals: Option<Vec<[f64; 3]>>,
    /// One time stamp per point (s), if known.
    pub times: Option<Vec<f64>>,
}

fn v(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

impl PointCloud {
    /// A cloud of positions only.
    pub fn new(points: Vec<[f64; 3]>) -> Self {
        PointCloud {
            points,
            normals: None,
            times: None,
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there is no point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Checks that normals and times have one entry per point and that every coordinate,
    /// normal component and time is finite.
    pub fn validate(&self) -> Result<(), ReconError> {
        if let Some(i) = self
            .points
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))
        {
            return Err(ReconError::InvalidInput(format!(
                "point {i} is not finite: {:?}",
                self.points[i]
            )));
        }
        if let Some(n) = &self.normals {
            if n.len() != self.points.len() {
                return Err(ReconError::InvalidInput(format!(
                    "{} normals for {} points",
                    n.len(),
                    self.points.len()
                )));
            }
            if let Some(i) = n.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
                return Err(ReconError::InvalidInput(format!(
                    "normal {i} is not finite: {:?}",
                    n[i]
                )));
            }
        }
        if let Some(t) = &self.times {
            if t.len() != self.points.len() {
                return Err(ReconError::InvalidInput(format!(
                    "{} times for {} points",
                    t.len(),
                    self.points.len()
                )));
            }
            if let Some(i) = t.iter().position(|x| !x.is_finite()) {
                return Err(ReconError::InvalidInput(format!(
                    "time {i} is not finite: {}",
                    t[i]
                )));
            }
        }
        Ok(())
    }

    /// Applies `p ↦ rot·p + trans` to every point and rotates the normals.
    pub fn transform(&mut self, rot: &UnitQuaternion<f64>, trans: Vector3<f64>) {
        for p in &mut self.points {
            let q = rot * v(*p) + trans;
            *p = [q.x, q.y, q.z];
        }
        if let Some(normals) = &mut self.normals {
            for n in normals {
                let q = rot * v(*n);
                *n = [q.x, q.y, q.z];
            }
        }
    }

    /// The points (with their normals and times) at `indices`, in that order; the indices
    /// must come from this cloud (out-of-range indices panic).
    pub(crate) fn select(&self, indices: &[usize]) -> PointCloud {
        PointCloud {
            points: indices.iter().map(|&i| self.points[i]).collect(),
            normals: self
                .normals
                .as_ref()
                .map(|n| indices.iter().map(|&i| n[i]).collect()),
            times: self
                .times
                .as_ref()
                .map(|t| indices.iter().map(|&i| t[i]).collect()),
        }
    }

    /// The points for which `keep[i]` holds, in their order (missing entries count as
    /// `false`).
    pub fn filter(&self, keep: &[bool]) -> PointCloud {
        let idx: Vec<usize> = (0..self.len())
            .filter(|&i| keep.get(i).copied().unwrap_or(false))
            .collect();
        self.select(&idx)
    }

    /// The points recorded at or before time `t` (all points if the cloud has no times).
    pub fn up_to(&self, t: f64) -> PointCloud {
        match &self.times {
            None => self.clone(),
            Some(times) => {
                let keep: Vec<bool> = times.iter().map(|&x| x <= t).collect();
                self.filter(&keep)
            }
        }
    }

    /// Axis-aligned bounds `(min, max)`, or `None` for an empty cloud.
    pub fn bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        bounds(&self.points)
    }
}

/// Errors unless every coordinate of `points` is finite (`what` names the set).
pub(crate) fn check_finite(what: &str, points: &[[f64; 3]]) -> Result<(), ReconError> {
    match points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        Some(i) => Err(ReconError::InvalidInput(format!(
            "{what}: point {i} is not finite: {:?}",
            points[i]
        ))),
        None => Ok(()),
    }
}

/// Axis-aligned bounds `(min, max)` of `points`, or `None` if there are none.
pub fn bounds(points: &[[f64; 3]]) -> Option<([f64; 3], [f64; 3])> {
    let first = *points.first()?;
    let mut lo = first;
    let mut hi = first;
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    Some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validate_catches_mismatches_and_nan() {
        let mut c = PointCloud::new(vec![[0.0; 3], [1.0, 0.0, 0.0]]);
        assert!(c.validate().is_ok());
        c.normals = Some(vec![[0.0, 0.0, 1.0]]);
        assert!(c.validate().is_err());
        c.normals = None;
        c.times = Some(vec![0.0, f64::NAN]);
        assert!(c.validate().is_err());
        c.times = None;
        c.points[1][2] = f64::INFINITY;
        assert!(c.validate().is_err());
    }

    #[test]
    fn transform_moves_points_and_rotates_normals() {
        let mut c = PointCloud::new(vec![[1.0, 0.0, 0.0]]);
        c.normals = Some(vec![[1.0, 0.0, 0.0]]);
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2);
        c.transform(&rot, Vector3::new(0.0, 0.0, 2.0));
        let p = c.points[0];
        let n = c.normals.as_ref().map(|n| n[0]).unwrap_or_default();
        assert!((p[0]).abs() < 1e-12 && (p[1] - 1.0).abs() < 1e-12 && (p[2] - 2.0).abs() < 1e-12);
        assert!((n[0]).abs() < 1e-12 && (n[1] - 1.0).abs() < 1e-12 && n[2].abs() < 1e-12);
    }

    #[test]
    fn up_to_keeps_earlier_points() {
        let mut c = PointCloud::new(vec![[0.0; 3], [1.0; 3], [2.0; 3]]);
        c.times = Some(vec![0.5, 2.0, 1.0]);
        let e = c.up_to(1.0);
        assert_eq!(e.points, vec![[0.0; 3], [2.0; 3]]);
        assert_eq!(e.times, Some(vec![0.5, 1.0]));
        assert_eq!(c.bounds(), Some(([0.0; 3], [2.0; 3])));
    }
}
