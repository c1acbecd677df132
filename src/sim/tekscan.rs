//! The real robot's tactile sensor (section 5.2.2, Fig. 17d): Tekscan patches of 4×3 or
//! 4×4 taxels (4×15 on the index finger's proximal link, "the base of the index finger")
//! on the palmar side of the finger links only. Each taxel reads the pressure over its
//! area, in signal units without a force scale, with noise. A link reports one contact
//! when its summed response passes a noise threshold: at the reading-weighted mean of its
//! taxels, with the normal from the link geometry (the palmar direction), and the summed
//! signal as its "force" (the paper's Table 5 reports signals).
//!
//! Geometry (every finger link frame of `model::hand`: the link runs along +z from its
//! joint, +x is palmar): the patch lies on the palmar surface `x = r` (the phalanx radius),
//! spans the link's width in y and its length in z (the distal patch reaches over the
//! fingertip's front); 4 taxels across, 3, 4 or 15 along. A contact is on the patch when
//! its normal points within 60° of the palmar direction and its projection falls inside
//! the patch; its force spreads over the taxels with a Gaussian footprint. Abduction links
//! and the thumb's short first link carry no patch.
use nalgebra::{Matrix3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{RawContact, SkinContact};
use crate::model::hand::FINGER_SEGMENTS;
use crate::model::{LinkPart, RobotSpec};

/// Radius of the phalanx capsules and half thickness of the boxes (m).
const PHALANX_RADIUS: f64 = 0.0098;
/// Fingertip sphere radius (m).
const TIP_RADIUS: f64 = 0.012;

/// Options of the Tekscan sensor mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TekscanOptions {
    /// Signal units per newton pressed on a patch (the sensor's unknown scale; 12 puts
    /// 0.5–1 N contacts at the paper's signals of about 6–13).
    pub gain: f64,
    /// Standard deviation of every taxel's noise (signal units); readings are clipped at 0.
    pub noise: f64,
    /// A link reports a contact when its summed response exceeds this (signal units).
    pub threshold: f64,
    /// Standard deviation of a contact's pressure footprint on the patch (m).
    pub footprint: f64,
}

impl Default for TekscanOptions {
    fn default() -> Self {
        Self {
            gain: 12.0,
            noise: 0.02,
            threshold: 1.0,
            footprint: 0.003,
        }
    }
}

/// One patch: a grid of taxels on a link's palmar surface.
#[derive(Debug, Clone, PartialEq)]
pub struct Patch {
    /// Robot link.
    pub link: usize,
    /// Taxels across the link (along y).
    pub cols: usize,
    /// Taxels along the link (along z).
    pub rows: usize,
    /// Extent along z (m): from `z0` to `z1`.
    pub z0: f64,
    /// See `z0`.
    pub z1: f64,
    /// Half width along y (m).
    pub half_width: f64,
}

impl Patch {
    /// Taxel centres in the link frame, row-major.
    pub fn taxels(&self) -> Vec<Vector3<f64>> {
        let dz = (self.z1 - self.z0) / self.rows as f64;
        let dy = 2.0 * self.half_width / self.cols as f64;
        let mut v = Vec::with_capacity(self.rows * self.cols);
        for r in 0..self.rows {
            for c in 0..self.cols {
                v.push(Vector3::new(
                    PHALANX_RADIUS,
                    -self.half_width + dy * (c as f64 + 0.5),
                    self.z0 + dz * (r as f64 + 0.5),
                ));
            }
        }
        v
    }
}

/// The patches of a robot: 4×4 on proximal and distal phalanxes, 4×3 on middle ones,
/// 4×15 on the index's proximal link; thumb as the fingers without its first link.
pub fn patches(robot: &RobotSpec) -> Vec<Patch> {
    robot
        .links
        .iter()
        .enumerate()
        .filter_map(|(link, l)| {
            let LinkPart::Finger {
                finger,
                segment,
                thumb,
            } = l.part
            else {
                return None;
            };
            if segment == 0 || (thumb && segment == 1) {
                return None;
            }
            let len = if thumb {
                crate::model::hand::THUMB_SEGMENTS[segment - 1]
            } else {
                FINGER_SEGMENTS[segment]
            };
            let rows = match (finger, segment, thumb) {
                (0, 1, false) => 15,
                (_, 2, _) => 3,
                _ => 4,
            };
            let z1 = if segment == 3 {
                len + 0.5 * TIP_RADIUS
            } else {
                len
            };
            Some(Patch {
                link,
                cols: 4,
                rows,
                z0: 0.0,
                z1,
                half_width: PHALANX_RADIUS,
            })
        })
        .collect()
}

/// The pose of a link's frame in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkFrame {
    /// Origin (m).
    pub pos: Vector3<f64>,
    /// Orientation (columns: the link's x, y, z in the world).
    pub rot: Matrix3<f64>,
}

/// Reads every patch: one contact per link whose summed response passes the threshold,
/// sorted by link. `frames[link]` is the link's frame; `rng` draws the noise.
pub fn read_patches(
    patches: &[Patch],
    frames: &[LinkFrame],
    raw: &[RawContact],
    opts: &TekscanOptions,
    rng: &mut ChaCha8Rng,
) -> Vec<SkinContact> {
    let mut out = Vec::new();
    let two_s2 = 2.0 * opts.footprint * opts.footprint;
    for p in patches {
        let Some(frame) = frames.get(p.link) else {
            continue;
        };
        let taxels = p.taxels();
        let mut readings = vec![0.0; taxels.len()];
        for c in raw.iter().filter(|c| c.link == p.link && c.force > 0.0) {
            let local = frame.rot.transpose() * (c.pos - frame.pos);
            let n = frame.rot.transpose() * c.normal;
            let on_patch =
                n.x > 0.5 && (p.z0..=p.z1).contains(&local.z) && local.y.abs() <= p.half_width;
            if !on_patch {
                continue;
            }
            let w: Vec<f64> = taxels
                .iter()
                .map(|t| {
                    let d2 = (t.y - local.y).powi(2) + (t.z - local.z).powi(2);
                    (-d2 / two_s2).exp()
                })
                .collect();
            let total: f64 = w.iter().sum();
            if total > 0.0 {
                for (r, wk) in readings.iter_mut().zip(&w) {
                    *r += opts.gain * c.force * wk / total;
                }
            }
        }
        for r in readings.iter_mut() {
            let noise: f64 = if opts.noise > 0.0 {
                // Box–Muller from two uniforms: rand's normal lives in rand_distr.
                let u1: f64 = rng.gen_range(f64::EPSILON..1.0);
                let u2: f64 = rng.gen_range(0.0..1.0);
                opts.noise * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
            } else {
                0.0
            };
            *r = (*r + noise).max(0.0);
        }
        let sum: f64 = readings.iter().sum();
        if sum > opts.threshold {
            let local = taxels
                .iter()
                .zip(&readings)
                .fold(Vector3::zeros(), |acc, (t, r)| acc + t * *r)
                / sum;
            out.push(SkinContact {
                link: p.link,
                pos: frame.pos + frame.rot * local,
                normal: frame.rot.column(0).into_owned(),
                force: sum,
            });
        }
    }
    out.sort_by_key(|c| c.link);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{robot_spec, HandKind};
    use rand::SeedableRng;

    fn frame() -> LinkFrame {
        LinkFrame {
            pos: Vector3::new(0.1, 0.2, 0.3),
            rot: Matrix3::identity(),
        }
    }

    #[test]
    fn the_allegro_layout_has_the_papers_patch_sizes() {
        let robot = robot_spec(HandKind::Allegro);
        let p = patches(&robot);
        // Three fingers × three phalanxes + the thumb's middle and distal links.
        assert_eq!(p.len(), 11);
        let sizes: Vec<(usize, usize)> = p.iter().map(|p| (p.cols, p.rows)).collect();
        assert_eq!(sizes[0], (4, 15));
        assert!(sizes[1..].iter().all(|s| *s == (4, 3) || *s == (4, 4)));
    }

    #[test]
    fn a_palmar_contact_reads_gain_times_force_at_its_place() {
        let patch = Patch {
            link: 0,
            cols: 4,
            rows: 4,
            z0: 0.0,
            z1: 0.04,
            half_width: PHALANX_RADIUS,
        };
        let opts = TekscanOptions {
            noise: 0.0,
            ..TekscanOptions::default()
        };
        let f = frame();
        let at = f.pos + Vector3::new(PHALANX_RADIUS, 0.002, 0.02);
        let raw = [RawContact {
            link: 0,
            pos: at,
            normal: Vector3::x(),
            force: 0.5,
        }];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let out = read_patches(std::slice::from_ref(&patch), &[f], &raw, &opts, &mut rng);
        assert_eq!(out.len(), 1);
        assert!((out[0].force - 6.0).abs() < 1e-9);
        assert_eq!(out[0].normal, Vector3::x());
        // The weighted mean of the taxels is near the contact (within a taxel pitch).
        assert!((out[0].pos - at).norm() < 0.005);
        // A contact on the back of the link, or below the threshold, is not seen.
        let back = [RawContact {
            normal: -Vector3::x(),
            ..raw[0]
        }];
        assert!(
            read_patches(std::slice::from_ref(&patch), &[f], &back, &opts, &mut rng).is_empty()
        );
        let light = [RawContact {
            force: 0.05,
            ..raw[0]
        }];
        assert!(read_patches(&[patch], &[f], &light, &opts, &mut rng).is_empty());
    }

    #[test]
    fn noise_alone_stays_below_the_threshold_and_is_seeded() {
        let robot = robot_spec(HandKind::Allegro);
        let p = patches(&robot);
        let frames = vec![frame(); robot.links.len()];
        let opts = TekscanOptions::default();
        let mut a = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..1000 {
            assert!(read_patches(&p, &frames, &[], &opts, &mut a).is_empty());
        }
        // Same seed, same readings.
        let raw = [RawContact {
            link: p[3].link,
            pos: frame().pos + Vector3::new(PHALANX_RADIUS, 0.0, 0.01),
            normal: Vector3::x(),
            force: 0.3,
        }];
        let r1 = read_patches(&p, &frames, &raw, &opts, &mut ChaCha8Rng::seed_from_u64(3));
        let r2 = read_patches(&p, &frames, &raw, &opts, &mut ChaCha8Rng::seed_from_u64(3));
        assert_eq!(r1, r2);
        assert_eq!(r1.len(), 1);
    }
}
