//! How the desired points in D\C move: the velocity v^j of Eqs. 17–18.
//!
//! - [`DesiredMotion::Explore`] (Eq. 18): towards the closest current contact, mixing its
//!   normal with the direction to it. Without a contact nothing guides the points, so
//!   Eq. 13 puts every joint in K and the robot holds its rest posture.
//! - [`DesiredMotion::Oppose`] (section 5.2, Fig. 14): along the line between the two
//!   dominant patches of a grasp opposition, each side towards the other, at a fixed speed
//!   (the paper: 5 cm/s). The line exists before any contact, so the points close in on
//!   the object from the preshape: only the joints on no desired chain hold the rest
//!   posture (Eq. 13 without its "C = ∅" clause).
use nalgebra::Vector3;

use super::{Contact, ContactOptions, PointKinematics};

/// v^j of Eq. 18: towards the closest contact i*, mixing its normal with the direction to
/// it. The normal points into the environment, so both terms move p^j towards the surface.
/// With `validity`, contacts whose surface faces away from p^j are skipped (footnote 9:
/// with our sign, valid when nᵢ·(p_cⁱ − p^j) > 0). With `balanced`, the direction is
/// 0.5 n + 0.5 unit(p_c − p) (the authors' code) instead of n + (p_c − p) (the paper's
/// text). `None` when no contact is usable.
pub fn exploration_velocity(
    p: &Vector3<f64>,
    contacts: &[Contact],
    speed: f64,
    validity: bool,
    balanced: bool,
) -> Option<Vector3<f64>> {
    let closest = contacts
        .iter()
        .filter(|c| !validity || c.normal.dot(&(c.pos - p)) > 0.0)
        .min_by(|a, b| {
            let da = (a.pos - p).norm_squared();
            let db = (b.pos - p).norm_squared();
            da.total_cmp(&db).then(a.link.cmp(&b.link))
        })?;
    let to = closest.pos - p;
    let w = if balanced {
        let d = to.norm();
        let unit = if d > 1e-12 { to / d } else { Vector3::zeros() };
        (closest.normal + unit) * 0.5
    } else {
        closest.normal + to
    };
    let norm = w.norm();
    if norm > 1e-12 {
        Some(w * (speed / norm))
    } else {
        None
    }
}

/// A grasp opposition: two dominant patches (links) and the links on each side.
#[derive(Debug, Clone, PartialEq)]
pub struct Opposition {
    /// Dominant patch of side A (the fingers; in the paper's power grasp the middle finger).
    pub dominant_a: usize,
    /// Dominant patch of side B (the thumb).
    pub dominant_b: usize,
    /// Links on side B; every other desired link is on side A.
    pub side_b: Vec<usize>,
    /// ‖v^j‖ (m/s). Paper footnote 8: 0.05.
    pub speed: f64,
}

/// The law that moves the desired points.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum DesiredMotion {
    /// Eq. 18, exploration.
    #[default]
    Explore,
    /// Grasp opposition.
    Oppose(Opposition),
}

impl DesiredMotion {
    /// Whether the motion is defined without any contact (then Eq. 13 does not put every
    /// joint in K when C = ∅).
    pub fn guides_without_contact(&self) -> bool {
        matches!(self, DesiredMotion::Oppose(_))
    }

    /// v^j of the desired point of `link` at `p`; `None` when nothing guides it. Eq. 18
    /// takes its speed λ and its variants from `opts`.
    pub fn velocity(
        &self,
        link: usize,
        p: &Vector3<f64>,
        contacts: &[Contact],
        points: &[Option<PointKinematics>],
        opts: &ContactOptions,
    ) -> Option<Vector3<f64>> {
        match self {
            DesiredMotion::Explore => exploration_velocity(
                p,
                contacts,
                opts.desired_speed,
                opts.validity_check,
                opts.balanced_direction,
            ),
            DesiredMotion::Oppose(o) => {
                let at = |l: usize| points.get(l).and_then(|k| k.as_ref()).map(|k| k.pos);
                let (a, b) = (at(o.dominant_a)?, at(o.dominant_b)?);
                let d = b - a;
                let n = d.norm();
                if !(n > 1e-9) {
                    return None;
                }
                let dir = if o.side_b.contains(&link) { -d } else { d };
                Some(dir * (o.speed / n))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    fn pk(x: f64, y: f64, z: f64) -> Option<PointKinematics> {
        Some(PointKinematics {
            pos: Vector3::new(x, y, z),
            jac: DMatrix::zeros(3, 1),
        })
    }

    #[test]
    fn opposition_closes_both_sides_at_the_set_speed() {
        let points = vec![pk(0.0, 0.0, 0.0), pk(0.0, 0.1, 0.0), pk(0.05, 0.0, 0.0)];
        let m = DesiredMotion::Oppose(Opposition {
            dominant_a: 0,
            dominant_b: 1,
            side_b: vec![1],
            speed: 0.05,
        });
        // Side A moves towards B's dominant patch, side B towards A's, both at 5 cm/s,
        // whatever the point's own position.
        let o = ContactOptions::default();
        let va = m.velocity(2, &Vector3::new(0.05, 0.0, 0.0), &[], &points, &o);
        let vb = m.velocity(1, &Vector3::new(0.0, 0.1, 0.0), &[], &points, &o);
        assert!((va.unwrap() - Vector3::new(0.0, 0.05, 0.0)).norm() < 1e-15);
        assert!((vb.unwrap() - Vector3::new(0.0, -0.05, 0.0)).norm() < 1e-15);
        assert!(m.guides_without_contact());
        assert!(!DesiredMotion::Explore.guides_without_contact());
        // Coincident patches: no direction.
        let same = vec![pk(0.0, 0.0, 0.0), pk(0.0, 0.0, 0.0)];
        assert!(m.velocity(0, &Vector3::zeros(), &[], &same, &o).is_none());
        // Explore without contacts: nothing guides.
        assert!(DesiredMotion::Explore
            .velocity(0, &Vector3::zeros(), &[], &points, &o)
            .is_none());
    }
}
