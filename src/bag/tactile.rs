//! The taxel-patch model of a tactile array, shared by `palpate import` (bags), the robot
//! bridge (live topics) and the simulated robot (which writes readings the same way).
//!
//! A link's taxels lie on a plane on the link's palmar side (its local +x, the direction
//! palpate's finger links press in): taxel (r, c) is at
//! `center + ((r − (rows−1)/2)·pitch) ẑ + ((c − (cols−1)/2)·pitch) ŷ` in the link's frame,
//! row-major in the message's `data` from `offset` on. A link whose readings sum above the
//! topic's threshold is one contact at the reading-weighted mean of its taxel positions
//! (negative readings count as zero), with normal the link's +x axis and force the sum.
use serde::{Deserialize, Serialize};

/// Default taxel pitch (m).
pub const DEFAULT_PITCH: f64 = 0.004;
/// Default patch centre in the link frame (m): on the palmar side, 2 cm along the link.
pub const DEFAULT_CENTER: [f64; 3] = [0.0098, 0.0, 0.02];

/// One link's patch of a tactile array.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkPatch {
    /// Model link (body) name.
    pub link: String,
    /// Index in `data` of the patch's first reading.
    pub offset: usize,
    /// Taxel rows (along the link).
    pub rows: usize,
    /// Taxel columns (across the link).
    pub cols: usize,
    /// Taxel pitch (m).
    #[serde(default = "default_pitch")]
    pub pitch: f64,
    /// Patch centre in the link frame (m).
    #[serde(default = "default_center")]
    pub center: [f64; 3],
}

fn default_pitch() -> f64 {
    DEFAULT_PITCH
}
fn default_center() -> [f64; 3] {
    DEFAULT_CENTER
}

/// One tactile topic: a `std_msgs/Float32MultiArray` (or any message with a numeric `data`
/// array) and the patches of its links.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TactileMap {
    /// Topic with a numeric `data` array.
    pub topic: String,
    /// A link is in contact when its readings sum above this.
    pub threshold: f64,
    /// The links' patches.
    pub links: Vec<LinkPatch>,
}

impl TactileMap {
    /// Readings a message of this topic must have at least.
    pub fn len(&self) -> usize {
        self.links
            .iter()
            .map(|p| p.offset.saturating_add(p.taxels()))
            .max()
            .unwrap_or(0)
    }

    /// Whether the topic has no patch.
    pub fn is_empty(&self) -> bool {
        self.links.is_empty()
    }
}

impl LinkPatch {
    /// Number of taxels.
    pub fn taxels(&self) -> usize {
        self.rows.saturating_mul(self.cols)
    }

    /// The contact a message's `data` shows on this patch: its position in the link frame
    /// and the summed reading, or `None` below `threshold`. `data` must hold the patch
    /// (see [`TactileMap::len`]).
    pub fn decode(&self, data: &[f64], threshold: f64) -> Option<([f64; 3], f64)> {
        let readings = &data[self.offset..self.offset + self.taxels()];
        let sum: f64 = readings.iter().map(|x| x.max(0.0)).sum();
        if !(sum > threshold) {
            return None;
        }
        let mut local = [0.0; 3];
        for r in 0..self.rows {
            for c in 0..self.cols {
                let w = readings[r * self.cols + c].max(0.0) / sum;
                let (dy, dz) = self.offset_of(r as f64, c as f64);
                local[0] += w * self.center[0];
                local[1] += w * (self.center[1] + dy);
                local[2] += w * (self.center[2] + dz);
            }
        }
        Some((local, sum))
    }

    /// Adds a contact of `force` at `local` (link frame) to `data`, spread bilinearly over
    /// the four taxels around its projection onto the patch (clamped to the patch), so that
    /// [`Self::decode`] gives back the projected point and the force.
    pub fn encode(&self, local: [f64; 3], force: f64, data: &mut [f64]) {
        if !(force > 0.0) || self.taxels() == 0 {
            return;
        }
        let half_r = (self.rows as f64 - 1.0) / 2.0;
        let half_c = (self.cols as f64 - 1.0) / 2.0;
        let r = ((local[2] - self.center[2]) / self.pitch + half_r).clamp(0.0, 2.0 * half_r);
        let c = ((local[1] - self.center[1]) / self.pitch + half_c).clamp(0.0, 2.0 * half_c);
        let (r0, c0) = (r.floor() as usize, c.floor() as usize);
        let (r1, c1) = ((r0 + 1).min(self.rows - 1), (c0 + 1).min(self.cols - 1));
        let (fr, fc) = (r - r0 as f64, c - c0 as f64);
        let cells = [
            (r0, c0, (1.0 - fr) * (1.0 - fc)),
            (r0, c1, (1.0 - fr) * fc),
            (r1, c0, fr * (1.0 - fc)),
            (r1, c1, fr * fc),
        ];
        for (rr, cc, w) in cells {
            data[self.offset + rr * self.cols + cc] += force * w;
        }
    }

    /// In-plane offset (y, z) of the (fractional) taxel position (r, c) from the centre.
    fn offset_of(&self, r: f64, c: f64) -> (f64, f64) {
        let dz = (r - (self.rows as f64 - 1.0) / 2.0) * self.pitch;
        let dy = (c - (self.cols as f64 - 1.0) / 2.0) * self.pitch;
        (dy, dz)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn patch() -> LinkPatch {
        LinkPatch {
            link: "l".into(),
            offset: 3,
            rows: 4,
            cols: 3,
            pitch: DEFAULT_PITCH,
            center: DEFAULT_CENTER,
        }
    }

    #[test]
    fn encode_then_decode_gives_the_projected_point_and_force() {
        let p = patch();
        for (y, z) in [(0.0, 0.02), (0.0031, 0.0177), (-0.002, 0.025)] {
            let mut data = vec![0.0; 3 + 12];
            p.encode([0.5, y, z], 0.8, &mut data);
            let (local, force) = p.decode(&data, 0.05).expect("above threshold");
            assert!((force - 0.8).abs() < 1e-12);
            assert!(
                (local[0] - DEFAULT_CENTER[0]).abs() < 1e-12,
                "on the patch plane"
            );
            assert!((local[1] - y).abs() < 1e-12 && (local[2] - z).abs() < 1e-12);
            assert!(
                data[..3].iter().all(|&x| x == 0.0),
                "nothing before the offset"
            );
        }
    }

    #[test]
    fn a_point_off_the_patch_lands_on_its_edge() {
        let p = patch();
        let mut data = vec![0.0; 15];
        p.encode([0.0, 1.0, -1.0], 1.0, &mut data);
        let (local, _) = p.decode(&data, 0.0).unwrap();
        assert!((local[1] - (DEFAULT_CENTER[1] + DEFAULT_PITCH)).abs() < 1e-12);
        assert!((local[2] - (DEFAULT_CENTER[2] - 1.5 * DEFAULT_PITCH)).abs() < 1e-12);
    }

    #[test]
    fn below_threshold_is_no_contact() {
        let p = patch();
        let mut data = vec![0.0; 15];
        p.encode([0.0, 0.0, 0.02], 0.04, &mut data);
        assert!(p.decode(&data, 0.05).is_none());
    }
}
