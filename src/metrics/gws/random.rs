//! Seeded random grasps: the inputs of the GWS's tests, of its reference comparison
//! (`tests/gws_reference.rs`) and of its benchmark ([`crate::bench`], which re-exports them).
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A random unit vector, uniform on the sphere (rejection sampling in the unit ball, away
/// from its centre): the grasp generator of the GWS benchmark ([`crate::bench`]) and tests.
pub fn random_unit(rng: &mut impl Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        );
        let n = v.norm();
        if n > 0.1 && n <= 1.0 {
            return v / n;
        }
    }
}

/// `count` random grasps of `contacts` contacts each (seeded): contacts uniform on a
/// sphere of radius 5 cm about the origin, normals towards the centre tilted by a random
/// vector of length 0.4. The batch of the GWS benchmark.
pub fn random_grasps(count: usize, contacts: usize, seed: u64) -> Vec<super::GraspContacts> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut unit = move || random_unit(&mut rng);
    (0..count)
        .map(|_| super::GraspContacts {
            center: [0.0; 3],
            torque_scale: None,
            contacts: (0..contacts)
                .map(|_| {
                    let d = unit();
                    let n = -d + unit() * 0.4;
                    super::GraspContact {
                        position: (d * 0.05).into(),
                        normal: n.into(),
                    }
                })
                .collect(),
        })
        .collect()
}
