//! Meshes generated from primitives that no built-in object resembles, for trying user
//! objects (`palpate object generate torus|mug`), for the tests of `--object-mesh` and for
//! the stress sweep (`palpate stress`): a torus (a hole through the middle), a mug (a cup
//! with a handle: a cavity and a loop), a box (a thin plate) and a star-shaped blob whose
//! radius varies with the direction (dents, lumps, a waist). All are closed and
//! outward-facing, in metres, z up.
use super::mesh::TriMesh;
use std::f64::consts::PI;

/// Reverses the faces of `m` if it encloses a negative volume.
fn outward(mut m: TriMesh) -> TriMesh {
    if m.signed_volume() < 0.0 {
        for f in &mut m.faces {
            f.swap(1, 2);
        }
    }
    m
}

/// A grid of `nu × nv` vertices, periodic in both directions, as quads split in two
/// triangles.
fn grid(nu: usize, nv: usize, at: impl Fn(usize, usize) -> [f64; 3]) -> TriMesh {
    let mut m = TriMesh::default();
    for i in 0..nu {
        for j in 0..nv {
            m.vertices.push(at(i, j));
        }
    }
    let id = |i: usize, j: usize| (i * nv + j) as u32;
    for i in 0..nu {
        for j in 0..nv {
            let (i1, j1) = ((i + 1) % nu, (j + 1) % nv);
            let (a, b, c, d) = (id(i, j), id(i1, j), id(i1, j1), id(i, j1));
            m.faces.push([a, b, c]);
            m.faces.push([a, c, d]);
        }
    }
    m
}

/// A torus about the z axis through the origin: major radius `major` (centre of the tube),
/// tube radius `minor`, `segments` around the axis and `segments / 2` (at least 8) around
/// the tube.
pub fn torus_mesh(major: f64, minor: f64, segments: usize) -> TriMesh {
    let nu = segments.max(8);
    let nv = (segments / 2).max(8);
    outward(grid(nu, nv, |i, j| {
        let u = 2.0 * PI * i as f64 / nu as f64;
        let w = 2.0 * PI * j as f64 / nv as f64;
        let rho = major + minor * w.cos();
        [rho * u.cos(), rho * u.sin(), minor * w.sin()]
    }))
}

/// A profile `[(ρ, z)]` with its segments subdivided to at most `max_edge`.
fn subdivide(profile: &[[f64; 2]], max_edge: f64) -> Vec<[f64; 2]> {
    let mut out = vec![profile[0]];
    for w in profile.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let n = ((len / max_edge).ceil() as usize).max(1);
        for k in 1..=n {
            let t = k as f64 / n as f64;
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    out
}

/// A mug: an open cylindrical cup of outer radius `radius`, height `height`, wall and base
/// `wall` thick (base centre at the origin, z up), and a handle on the +x side, a tube of
/// radius `0.07 · height` bent along a circle of radius `0.3 · height` about the cup's
/// mid-height, whose capped ends are buried in the wall. `segments` around the axis.
pub fn mug_mesh(radius: f64, height: f64, wall: f64, segments: usize) -> TriMesh {
    let n = segments.max(12);
    let inner = radius - wall;
    let profile = subdivide(
        &[
            [0.0, 0.0],
            [radius, 0.0],
            [radius, height],
            [inner, height],
            [inner, wall],
            [0.0, wall],
        ],
        2.0 * PI * radius / n as f64,
    );
    let mut m = outward(TriMesh::revolve(&profile, n));

    // The handle: centre C on the outer wall at mid-height, arc in the xz plane from
    // angle −φ0 to φ0 (through +x), the ends at the middle of the wall.
    let (bend, tube) = (0.3 * height, 0.07 * height);
    let c = [radius, 0.0, 0.5 * height];
    let phi0 = (-(0.5 * wall) / bend).acos();
    let (na, nt) = (n, (n / 3).max(8));
    let point = |phi: f64, psi: f64| {
        let n1 = [phi.cos(), 0.0, phi.sin()];
        let r = bend + tube * psi.cos();
        [c[0] + r * n1[0], c[1] + tube * psi.sin(), c[2] + r * n1[2]]
    };
    let angle = |i: usize| -phi0 + 2.0 * phi0 * i as f64 / (na - 1) as f64;
    let mut h = TriMesh::default();
    for i in 0..na {
        for j in 0..nt {
            h.vertices
                .push(point(angle(i), 2.0 * PI * j as f64 / nt as f64));
        }
    }
    let id = |i: usize, j: usize| (i * nt + j) as u32;
    for i in 0..na - 1 {
        for j in 0..nt {
            let j1 = (j + 1) % nt;
            // Around the tube, then along the arc: outward.
            h.faces.push([id(i, j), id(i, j1), id(i + 1, j1)]);
            h.faces.push([id(i, j), id(i + 1, j1), id(i + 1, j)]);
        }
    }
    // Caps: a fan from the tube's centre at each end.
    for (i, sign) in [(0usize, -1.0), (na - 1, 1.0)] {
        let phi = angle(i);
        let centre = h.push_vertex([c[0] + bend * phi.cos(), c[1], c[2] + bend * phi.sin()]);
        // Outward: along the arc's tangent at the end (−T at the start, +T at the end).
        let t = [-phi.sin() * sign, 0.0, phi.cos() * sign];
        for j in 0..nt {
            let (a, b) = (id(i, j), id(i, (j + 1) % nt));
            let mut f = [centre, a, b];
            let [p, q, r] = f.map(|k| h.vertices[k as usize]);
            let u = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
            let w = [r[0] - p[0], r[1] - p[1], r[2] - p[2]];
            let nrm = [
                u[1] * w[2] - u[2] * w[1],
                u[2] * w[0] - u[0] * w[2],
                u[0] * w[1] - u[1] * w[0],
            ];
            if nrm[0] * t[0] + nrm[1] * t[1] + nrm[2] * t[2] < 0.0 {
                f.swap(1, 2);
            }
            h.faces.push(f);
        }
    }
    m.append(&outward(h));
    m
}

/// The closed surface of the box `[−h, h]`, its longest side cut in `segments` (at least
/// one) and the others in proportion.
pub fn box_mesh(h: [f64; 3], segments: usize) -> TriMesh {
    let longest = h.iter().copied().fold(0.0, f64::max);
    let counts = h.map(|x| ((segments.max(1) as f64 * x / longest).ceil() as usize).max(1));
    weld(TriMesh::box_grid(h, counts))
}

/// A closed star-shaped surface about the origin: the point in the unit direction `d` is at
/// `radius(d)` (m; clamped to at least 1 % of its largest value, so the surface never passes
/// through the origin). A cube's faces cut in `segments × segments` (at least 2) are pushed
/// out onto it.
pub fn star_mesh(radius: impl Fn([f64; 3]) -> f64, segments: usize) -> TriMesh {
    let n = segments.max(2);
    let mut m = weld(TriMesh::box_grid([1.0; 3], [n; 3]));
    let radii: Vec<f64> = m
        .vertices
        .iter()
        .map(|v| {
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            radius(v.map(|x| x / l))
        })
        .collect();
    let floor = 0.01 * radii.iter().copied().fold(0.0, f64::max);
    for (v, r) in m.vertices.iter_mut().zip(radii) {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        *v = v.map(|x| x / l * r.max(floor));
    }
    outward(m)
}

/// One Gaussian lump (positive `amplitude`) or dent (negative) of a [`blob_mesh`]: the
/// radius at direction `d` is scaled by `1 + amplitude · exp(−angle(d, centre)² / width²)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lump {
    /// Unit direction of its centre.
    pub centre: [f64; 3],
    /// Relative change of the radius at the centre.
    pub amplitude: f64,
    /// Angular width (rad).
    pub width: f64,
}

/// A sphere of radius `radius` with `lumps` on it ([`star_mesh`]).
pub fn blob_mesh(radius: f64, lumps: &[Lump], segments: usize) -> TriMesh {
    star_mesh(
        |d| {
            let scale: f64 = lumps
                .iter()
                .map(|l| {
                    let c = d[0] * l.centre[0] + d[1] * l.centre[1] + d[2] * l.centre[2];
                    let angle = c.clamp(-1.0, 1.0).acos();
                    l.amplitude * (-(angle / l.width).powi(2)).exp()
                })
                .sum();
            radius * (1.0 + scale)
        },
        segments,
    )
}

/// A peanut along x: radius `radius · (a + (1 − a) d_x²)` in direction `d`, with the waist
/// `a · radius` (concave for `a < 2/3`).
pub fn peanut_mesh(radius: f64, waist: f64, segments: usize) -> TriMesh {
    star_mesh(|d| radius * (waist + (1.0 - waist) * d[0] * d[0]), segments)
}

/// Merges the vertices `box_grid` repeats along the cube's edges (exactly equal
/// coordinates), so that the surface is closed.
fn weld(m: TriMesh) -> TriMesh {
    let mut index = std::collections::HashMap::new();
    let mut out = TriMesh::default();
    let remap: Vec<u32> = m
        .vertices
        .iter()
        .map(|v| {
            let key = v.map(f64::to_bits);
            *index.entry(key).or_insert_with(|| out.push_vertex(*v))
        })
        .collect();
    out.faces = m
        .faces
        .iter()
        .map(|f| f.map(|k| remap[k as usize]))
        .collect();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torus_is_closed_with_the_analytic_volume_and_area() {
        let (r0, r1) = (0.06, 0.02);
        let m = torus_mesh(r0, r1, 96);
        assert!(m.is_closed());
        let vol = 2.0 * PI * PI * r0 * r1 * r1;
        let area = 4.0 * PI * PI * r0 * r1;
        assert!(
            (m.signed_volume() - vol).abs() / vol < 0.01,
            "{}",
            m.signed_volume()
        );
        assert!((m.area() - area).abs() / area < 0.01);
    }

    #[test]
    fn mug_is_two_closed_outward_shells() {
        let m = mug_mesh(0.04, 0.1, 0.005, 48);
        assert!(m.is_closed(), "mug mesh has cracks");
        let cup = PI * (0.04f64.powi(2) * 0.1 - 0.035f64.powi(2) * 0.095);
        assert!(
            m.signed_volume() > cup * 0.98,
            "{} vs cup {cup}",
            m.signed_volume()
        );
        let (lo, hi) = super::super::mesh_repair::mesh_aabb(&m);
        assert!(hi[0] > 0.04 + 0.03 && lo[0] < -0.039 && hi[2] <= 0.1 + 1e-12);
    }

    #[test]
    fn boxes_blobs_and_peanuts_are_closed_with_the_expected_volumes() {
        let plate = box_mesh([0.1, 0.075, 0.004], 20);
        assert!(plate.is_closed());
        let v = 8.0 * 0.1 * 0.075 * 0.004;
        assert!((plate.signed_volume() - v).abs() < 1e-12 * v.max(1.0));
        // A plain blob is a sphere (within the facets' chord error).
        let ball = blob_mesh(0.05, &[], 24);
        assert!(ball.is_closed());
        let v = 4.0 / 3.0 * PI * 0.05f64.powi(3);
        assert!(
            (ball.signed_volume() - v).abs() / v < 0.01,
            "{}",
            ball.signed_volume()
        );
        // A dent takes volume away, a lump adds it.
        let dent = Lump {
            centre: [0.0, 0.0, 1.0],
            amplitude: -0.4,
            width: 0.5,
        };
        let dented = blob_mesh(0.05, &[dent], 24);
        let lumped = blob_mesh(
            0.05,
            &[Lump {
                amplitude: 0.4,
                ..dent
            }],
            24,
        );
        assert!(dented.is_closed() && lumped.is_closed());
        assert!(dented.signed_volume() < 0.97 * v && lumped.signed_volume() > 1.03 * v);
        // The peanut's ends are at ± radius on x, its waist radius × waist on y at x = 0.
        let p = peanut_mesh(0.06, 0.5, 24);
        assert!(p.is_closed() && p.signed_volume() > 0.0);
        let (lo, hi) = super::super::mesh_repair::mesh_aabb(&p);
        assert!((hi[0] - 0.06).abs() < 1e-9 && (lo[0] + 0.06).abs() < 1e-9);
        let waist = p
            .vertices
            .iter()
            .any(|v| v[0].abs() < 1e-12 && v[2].abs() < 1e-12 && (v[1] - 0.03).abs() < 1e-12);
        assert!(waist, "no vertex on the waist");
    }
}
