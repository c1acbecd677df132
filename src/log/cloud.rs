//! [`TactileCloud`]: every tactile contact position seen so far, deduplicated on a voxel grid
//! so that a finger resting on the same spot adds nothing and the cloud stays bounded.
use std::collections::HashSet;

/// Accumulated contact positions: at most one point per voxel, at most `max_points` points.
#[derive(Debug, Clone)]
pub struct TactileCloud {
    voxel: f64,
    max_points: usize,
    occupied: HashSet<[i64; 3]>,
    points: Vec<[f32; 3]>,
    dropped: u64,
    changed: bool,
}

impl TactileCloud {
    /// An empty cloud with voxels of edge `voxel` (m), holding at most `max_points` points.
    pub fn new(voxel: f64, max_points: usize) -> Self {
        TactileCloud {
            voxel: if voxel > 0.0 { voxel } else { 1e-3 },
            max_points,
            occupied: HashSet::new(),
            points: Vec::new(),
            dropped: 0,
            changed: false,
        }
    }

    /// Adds `pos` unless its voxel already holds a point (or it is not finite, or the cloud
    /// is full). Returns whether the point was added.
    pub fn insert(&mut self, pos: [f64; 3]) -> bool {
        if !pos.iter().all(|c| c.is_finite()) {
            return false;
        }
        let key = pos.map(|c| (c / self.voxel).floor() as i64);
        if self.occupied.contains(&key) {
            return false;
        }
        if self.points.len() >= self.max_points {
            self.dropped += 1;
            return false;
        }
        self.occupied.insert(key);
        self.points.push(pos.map(|c| c as f32));
        self.changed = true;
        true
    }

    /// The points, first-seen order, one per voxel.
    pub fn points(&self) -> &[[f32; 3]] {
        &self.points
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there is no point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Points refused because the cloud was full (each refused contact counts once per step).
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Whether points were added since the last call; resets the flag.
    pub fn take_changed(&mut self) -> bool {
        std::mem::take(&mut self.changed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeated_and_nearby_contacts_add_one_point() {
        let mut cloud = TactileCloud::new(0.002, 100);
        assert!(cloud.insert([0.0101, 0.0, 0.0]));
        assert!(!cloud.insert([0.0101, 0.0, 0.0]));
        assert!(!cloud.insert([0.0115, 0.0005, 0.0019])); // same 2 mm voxel
        assert!(cloud.insert([0.0125, 0.0, 0.0])); // next voxel
        assert!(!cloud.insert([f64::NAN, 0.0, 0.0]));
        assert_eq!(cloud.len(), 2);
    }

    #[test]
    fn the_cap_bounds_the_cloud() {
        let mut cloud = TactileCloud::new(0.001, 10);
        for i in 0..100 {
            cloud.insert([i as f64 * 0.01, 0.0, 0.0]);
        }
        assert_eq!(cloud.len(), 10);
        assert_eq!(cloud.dropped(), 90);
    }
}
