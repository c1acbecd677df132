//! The primitive wrenches of a grasp: the edges of each contact's linearised friction
//! cone, as forces and torques about the centre (see the [conventions](super)).

use nalgebra::Vector3;

use super::{ContactProblem, GraspContact, GwsError, GwsOptions};

/// An orthonormal tangent basis `(t1, t2)` of the unit vector `n`, with
/// `t1 × t2 = n`: `t1` is `n` crossed with the coordinate axis least aligned with
/// `n` (the first such axis on ties), normalised, and `t2 = n × t1`. For an
/// axis-aligned normal both tangents are axis-aligned.
pub(super) fn tangent_basis(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = n.abs();
    let axis = if a.x <= a.y && a.x <= a.z {
        Vector3::x()
    } else if a.y <= a.z {
        Vector3::y()
    } else {
        Vector3::z()
    };
    // |n × axis| ≥ √(2/3) since the chosen axis makes an angle ≥ 54.7° with n.
    let t1 = n.cross(&axis).normalize();
    let t2 = n.cross(&t1);
    (t1, t2)
}

/// `v` scaled to unit length, or `None` for the zero vector. Scales by the largest
/// component first so that huge or tiny (but finite) vectors normalise accurately.
pub(super) fn unit_vector(v: [f64; 3]) -> Option<Vector3<f64>> {
    let v = Vector3::from(v);
    let amax = v.amax();
    if amax == 0.0 {
        return None;
    }
    let v = v / amax;
    Some(v / v.norm())
}

/// The primitive wrenches and the torque scale used, with the tangent basis of
/// contact `i` (given its unit normal) chosen by `tangents` (the tests use this to
/// rotate the friction pyramids with the grasp).
pub(super) fn wrenches_with_tangents<F>(
    contacts: &[GraspContact],
    center: [f64; 3],
    opts: &GwsOptions,
    tangents: F,
) -> Result<(Vec<[f64; 6]>, f64), GwsError>
where
    F: Fn(usize, &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>),
{
    opts.validate()?;
    if !center.iter().all(|x| x.is_finite()) {
        return Err(GwsError::InvalidCenter(center));
    }
    let c = Vector3::from(center);
    let invalid = |index, problem| GwsError::InvalidContact { index, problem };

    // Lever arms and unit normals, checked.
    let mut arms = Vec::with_capacity(contacts.len());
    let mut largest_arm = 0.0_f64;
    for (index, contact) in contacts.iter().enumerate() {
        if !contact.position.iter().all(|x| x.is_finite()) {
            return Err(invalid(index, ContactProblem::NonFinitePosition));
        }
        if !contact.normal.iter().all(|x| x.is_finite()) {
            return Err(invalid(index, ContactProblem::NonFiniteNormal));
        }
        let n = unit_vector(contact.normal).ok_or(invalid(index, ContactProblem::ZeroNormal))?;
        let r = Vector3::from(contact.position) - c;
        let length = r.norm();
        if !length.is_finite() {
            return Err(invalid(index, ContactProblem::TorqueOverflow));
        }
        largest_arm = largest_arm.max(length);
        arms.push((r, n));
    }
    let rho = match opts.torque_scale {
        Some(rho) => rho,
        None if largest_arm > 0.0 => largest_arm,
        // Every contact at the centre (or no contact): torques vanish whatever ρ.
        None => 1.0,
    };

    let m = opts.edges;
    let directions: Vec<(f64, f64)> = (0..m)
        .map(|k| {
            let theta = std::f64::consts::TAU * k as f64 / m as f64;
            (theta.cos(), theta.sin())
        })
        .collect();
    let mut wrenches = Vec::with_capacity(contacts.len() * m);
    for (index, (r, n)) in arms.iter().enumerate() {
        let (t1, t2) = tangents(index, n);
        for &(cos, sin) in &directions {
            let f = n + (t1 * cos + t2 * sin) * opts.mu;
            let tau = r.cross(&f) / rho;
            let w = [f.x, f.y, f.z, tau.x, tau.y, tau.z];
            if !w.iter().all(|x| x.is_finite()) {
                return Err(invalid(index, ContactProblem::TorqueOverflow));
            }
            wrenches.push(w);
        }
    }
    Ok((wrenches, rho))
}
