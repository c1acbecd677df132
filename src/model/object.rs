//! Objects to explore and grasp: a union of convex primitives (MuJoCo collides each as
//! itself, so the union may be concave), its mass properties for the grasp metrics, its
//! exact surface as a triangle mesh, and area-uniform samples of that surface.
//!
//! Add an object with the builder, e.g.
//! `ObjectSpec::new("pear").sphere([0.0, 0.0, 0.0], 0.05).sphere([0.0, 0.0, 0.06], 0.035)`;
//! the built-in ones are listed by [`builtin_object_names`].
//!
//! The object is a static body in the simulation (welded to the world), so its mass and
//! centre of mass matter only for the metrics (wrenches about the centre of mass). The
//! builder starts from [`DEFAULT_OBJECT_MASS`] and the origin and keeps what it is given
//! with [`ObjectSpec::mass`] / [`ObjectSpec::com`]; [`ObjectSpec::estimated_com`] computes
//! the uniform-density centroid of the union if needed.
//!
//! Concave objects whose pieces only approximate the shape (the cups, `create`) and objects
//! whose union of pieces would give a ragged mesh (`mailbox`) carry an analytic
//! [`Surface`]: it gives their collision pieces ([`ObjectSpec::from_surface`]) and their
//! ground truth ([`ObjectSpec::truth_mesh`], [`ObjectSpec::sample_surface`]).
//!
//! A user mesh object ([`ObjectSpec::from_mesh`], built by
//! [`MeshObjectOptions::object`](super::mesh_object::MeshObjectOptions::object)) has no
//! primitives: its collision pieces are [`ConvexHull`]s and its truth is the mesh itself.
use super::arched_box::ArchedBox;
use super::cup::{CupProfile, CupShape};
use super::hull::ConvexHull;
use super::mesh::TriMesh;
use super::pocketed_disk::PocketedDisk;
use super::primitive::{Primitive, SurfacePoint};
use super::surface::Surface;
use super::ModelError;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Options of [`ObjectSpec::truth_mesh_with`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeshOptions {
    /// Longest triangle edge (m). The default 3 mm gives a sag below 0.06 mm on a 2 cm
    /// radius, and an area error well below 1 % on the built-in objects.
    pub max_edge: f64,
}

impl Default for MeshOptions {
    fn default() -> Self {
        MeshOptions { max_edge: 0.003 }
    }
}

/// An object: a union of primitives in its own frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectSpec {
    /// Name (used in logs and by the registry).
    pub name: String,
    /// The convex pieces; the object is their union.
    pub primitives: Vec<Primitive>,
    /// Mass (kg), for the metrics.
    pub mass: f64,
    /// Centre of mass in the object frame (m), for the metrics.
    pub com: [f64; 3],
    /// The exact surface, when the primitives only approximate it; `None` means the
    /// surface is the union of the primitives.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surface: Option<Surface>,
    /// Convex hulls, further collision pieces (a user mesh's convex decomposition); the
    /// object is the union of these and the primitives.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub hulls: Vec<ConvexHull>,
    /// The exact surface as a mesh (a user mesh object's ground truth), which the hulls only
    /// approximate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<TriMesh>,
}

/// Default mass of a user object (kg).
pub const DEFAULT_OBJECT_MASS: f64 = 0.3;

impl ObjectSpec {
    /// An empty object with the default mass and the centre of mass at the origin.
    pub fn new(name: impl Into<String>) -> Self {
        ObjectSpec {
            name: name.into(),
            primitives: Vec::new(),
            mass: DEFAULT_OBJECT_MASS,
            com: [0.0; 3],
            surface: None,
            hulls: Vec::new(),
            mesh: None,
        }
    }

    /// A user mesh object: `hulls` are its collision pieces, `truth` its exact surface; the
    /// centre of mass is the uniform-density centroid of the solid `truth` encloses (of the
    /// hulls when `truth` encloses no volume, as an open mesh).
    pub fn from_mesh(
        name: impl Into<String>,
        truth: TriMesh,
        hulls: Vec<ConvexHull>,
        mass: f64,
    ) -> Self {
        let mut spec = ObjectSpec::new(name).mass(mass);
        spec.hulls = hulls;
        spec.com = if truth.signed_volume() > 0.0 {
            truth.solid_centroid()
        } else {
            let mut union = TriMesh::default();
            spec.hulls.iter().for_each(|h| union.append(&h.mesh()));
            union.solid_centroid()
        };
        spec.mesh = Some(truth);
        spec
    }

    /// An object given by its exact surface: the collision primitives are the surface's
    /// convex pieces, the centre of mass is the uniform-density centroid of the solid the
    /// surface encloses (from its mesh at 5 mm edges).
    pub fn from_surface(name: impl Into<String>, surface: Surface, mass: f64) -> Self {
        ObjectSpec {
            name: name.into(),
            primitives: surface.primitives(),
            mass,
            com: surface.mesh(0.005).solid_centroid(),
            surface: Some(surface),
            hulls: Vec::new(),
            mesh: None,
        }
    }

    /// The object's shape scaled by `s` about its origin, its mass kept, for an object made
    /// of primitives only (a built-in one); `None` for one with an exact surface, hulls or a
    /// mesh, or for `s` not finite and positive. (Exp 4's object hangs on an explicit
    /// spring of fixed stiffness: scaling the mass too, by s³, and the inertia by s⁵ would
    /// make it unstable at 1 kHz for s = 0.5, ω·dt ≈ 1.5 about the rotational axes.)
    pub fn scaled(&self, s: f64) -> Option<ObjectSpec> {
        if !(s > 0.0 && s.is_finite())
            || self.surface.is_some()
            || !self.hulls.is_empty()
            || self.mesh.is_some()
        {
            return None;
        }
        Some(ObjectSpec {
            name: self.name.clone(),
            primitives: self.primitives.iter().map(|p| p.scaled(s)).collect(),
            mass: self.mass,
            com: self.com.map(|x| x * s),
            surface: None,
            hulls: Vec::new(),
            mesh: None,
        })
    }

    /// The cup description if this object is a cup.
    pub fn cup(&self) -> Option<&CupShape> {
        match &self.surface {
            Some(Surface::Cup(c)) => Some(c),
            _ => None,
        }
    }

    /// Height of a cup's rim above the object origin (m); `None` if not a cup.
    pub fn rim_height(&self) -> Option<f64> {
        self.cup().map(CupShape::rim_height)
    }

    /// Height of a cup's inner floor above the object origin (m); `None` if not a cup.
    pub fn floor_height(&self) -> Option<f64> {
        self.cup().map(CupShape::floor_height)
    }

    /// A cup's inner radius at height `z` (object frame, m): `None` if not a cup or if `z`
    /// is below the floor or above the rim.
    pub fn inner_radius_at(&self, z: f64) -> Option<f64> {
        self.cup().and_then(|c| c.inner_radius_at(z))
    }

    /// Adds a primitive.
    pub fn primitive(mut self, p: Primitive) -> Self {
        self.primitives.push(p);
        self
    }

    /// Adds a sphere.
    pub fn sphere(self, center: [f64; 3], radius: f64) -> Self {
        self.primitive(Primitive::Sphere { center, radius })
    }

    /// Adds a box given its centre, half extents and orientation `(w, x, y, z)`.
    pub fn boxed(self, center: [f64; 3], half_extents: [f64; 3], quat: [f64; 4]) -> Self {
        self.primitive(Primitive::Box {
            center,
            half_extents,
            quat,
        })
    }

    /// Adds a capsule around the segment `from`–`to`.
    pub fn capsule(self, from: [f64; 3], to: [f64; 3], radius: f64) -> Self {
        self.primitive(Primitive::Capsule { from, to, radius })
    }

    /// Adds a cylinder with caps centred at `from` and `to`.
    pub fn cylinder(self, from: [f64; 3], to: [f64; 3], radius: f64) -> Self {
        self.primitive(Primitive::Cylinder { from, to, radius })
    }

    /// Sets the mass (kg).
    pub fn mass(mut self, mass: f64) -> Self {
        self.mass = mass;
        self
    }

    /// Sets the centre of mass (object frame).
    pub fn com(mut self, com: [f64; 3]) -> Self {
        self.com = com;
        self
    }

    /// Whether `p` (object frame) is strictly inside the union.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        self.primitives.iter().any(|q| q.contains(p)) || self.hulls.iter().any(|h| h.contains(p))
    }

    /// Signed distance to the union's surface: exact outside and on the surface, a lower
    /// bound on the depth inside (the minimum of the pieces' distances).
    pub fn signed_distance(&self, p: [f64; 3]) -> f64 {
        self.primitives
            .iter()
            .map(|q| q.signed_distance(p))
            .chain(self.hulls.iter().map(|h| h.signed_distance(p)))
            .fold(f64::INFINITY, f64::min)
    }

    /// Largest distance from `c` to the object (GraspIt's `maxRadius` when `c` is the
    /// centre of mass).
    pub fn max_distance_from(&self, c: [f64; 3]) -> f64 {
        self.primitives
            .iter()
            .map(|q| q.max_distance_from(c))
            .chain(self.hulls.iter().map(|h| h.max_distance_from(c)))
            .fold(0.0, f64::max)
    }

    /// The primitives placed in the world at pose `(pos, quat)`.
    pub fn world_primitives(&self, pos: [f64; 3], quat: [f64; 4]) -> Vec<Primitive> {
        self.primitives
            .iter()
            .map(|p| p.transformed(pos, quat))
            .collect()
    }

    /// Axis-aligned bounding box `(min, max)` of the object placed at `(pos, quat)`.
    pub fn world_aabb(&self, pos: [f64; 3], quat: [f64; 4]) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in self.world_primitives(pos, quat) {
            let (a, b) = p.aabb();
            for k in 0..3 {
                lo[k] = lo[k].min(a[k]);
                hi[k] = hi[k].max(b[k]);
            }
        }
        let rot =
            UnitQuaternion::from_quaternion(Quaternion::new(quat[0], quat[1], quat[2], quat[3]));
        for h in &self.hulls {
            for p in &h.vertices {
                let w = rot * Vector3::from(*p) + Vector3::from(pos);
                for k in 0..3 {
                    lo[k] = lo[k].min(w[k]);
                    hi[k] = hi[k].max(w[k]);
                }
            }
        }
        (lo, hi)
    }

    fn inside_other(&self, skip: usize, p: [f64; 3]) -> bool {
        self.primitives
            .iter()
            .enumerate()
            .any(|(k, q)| k != skip && q.contains(p))
    }

    /// The ground-truth surface with the default [`MeshOptions`].
    pub fn truth_mesh(&self) -> TriMesh {
        self.truth_mesh_with(&MeshOptions::default())
    }

    /// The ground-truth surface. With a [`Surface`], its closed mesh. Otherwise each
    /// primitive's triangulated surface without the triangles whose centroid lies inside
    /// another primitive. Vertices lie on the exact surface; along the intersection curves
    /// of a union the mesh is ragged by up to one triangle.
    pub fn truth_mesh_with(&self, opts: &MeshOptions) -> TriMesh {
        if let Some(m) = &self.mesh {
            return m.clone();
        }
        if let Some(s) = &self.surface {
            return s.mesh(opts.max_edge);
        }
        let mut out = TriMesh::default();
        for (k, p) in self.primitives.iter().enumerate() {
            let mut m = p.triangulate(opts.max_edge);
            let centroids: Vec<[f64; 3]> = (0..m.faces.len()).map(|i| m.face_centroid(i)).collect();
            m.retain_faces(|i| !self.inside_other(k, centroids[i]));
            out.append(&m);
        }
        out
    }

    /// `n` points drawn uniformly by area from the exact union surface, with outward
    /// normals; deterministic for a given `seed`. Each draw picks a primitive with
    /// probability proportional to its area, a uniform point on it, and rejects the point if
    /// it lies inside another primitive. With a [`Surface`], the points are drawn by area
    /// from its [`truth_mesh`](Self::truth_mesh), with the faces' normals (within the chord
    /// sag, below 0.02 mm, of the exact surface).
    pub fn sample_surface(&self, n: usize, seed: u64) -> Vec<SurfacePoint> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        if self.surface.is_some() || self.mesh.is_some() {
            return self.truth_mesh().sample(n, &mut rng);
        }
        let areas: Vec<f64> = self.primitives.iter().map(|p| p.area()).collect();
        let total: f64 = areas.iter().sum();
        let mut out = Vec::with_capacity(n);
        if self.primitives.is_empty() || total <= 0.0 {
            return out;
        }
        // A union always exposes some surface; the cap only guards degenerate input.
        let max_tries = 1000 * n.max(1);
        for _ in 0..max_tries {
            if out.len() == n {
                break;
            }
            let mut x = rng.gen_range(0.0..total);
            let mut k = areas.len() - 1;
            for (i, a) in areas.iter().enumerate() {
                if x < *a {
                    k = i;
                    break;
                }
                x -= a;
            }
            let s = self.primitives[k].sample(&mut rng);
            if !self.inside_other(k, s.pos) {
                out.push(s);
            }
        }
        out
    }

    /// Inertia tensor about the centre of mass `com` (kg·m², row-major 3×3) of the solid
    /// union at uniform density with the object's mass, estimated on a regular grid of
    /// `n`³ cells over its bounding box.
    pub fn estimated_inertia(&self, n: usize) -> [[f64; 3]; 3] {
        let cells = self.interior_cells(n);
        let mut acc = [[0.0; 3]; 3];
        for p in &cells {
            let r: [f64; 3] = std::array::from_fn(|k| p[k] - self.com[k]);
            let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
            for a in 0..3 {
                for b in 0..3 {
                    acc[a][b] += if a == b { r2 } else { 0.0 } - r[a] * r[b];
                }
            }
        }
        let m = self.mass / cells.len().max(1) as f64;
        acc.map(|row| row.map(|x| x * m))
    }

    /// Centres of the cells of a regular `n`³ grid over the primitives' bounding box that
    /// lie inside the union (the quadrature of the mass properties).
    fn interior_cells(&self, n: usize) -> Vec<[f64; 3]> {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let boxes = self.primitives.iter().map(Primitive::aabb);
        for (a, b) in boxes.chain(self.hulls.iter().map(ConvexHull::aabb)) {
            for k in 0..3 {
                lo[k] = lo[k].min(a[k]);
                hi[k] = hi[k].max(b[k]);
            }
        }
        let mut out = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for l in 0..n {
                    let t = [i, j, l];
                    let p: [f64; 3] = std::array::from_fn(|k| {
                        lo[k] + (hi[k] - lo[k]) * (t[k] as f64 + 0.5) / n as f64
                    });
                    if self.contains(p) {
                        out.push(p);
                    }
                }
            }
        }
        out
    }

    /// Centroid of the solid union, estimated on a regular grid of `n`³ cells over its
    /// bounding box (what the built-in objects' `com` was computed with).
    pub fn estimated_com(&self, n: usize) -> [f64; 3] {
        let cells = self.interior_cells(n);
        let mut sum = [0.0; 3];
        for p in &cells {
            for k in 0..3 {
                sum[k] += p[k];
            }
        }
        let c = cells.len().max(1) as f64;
        [sum[0] / c, sum[1] / c, sum[2] / c]
    }
}

/// Names of the built-in objects.
pub fn builtin_object_names() -> &'static [&'static str] {
    &[
        "spheres",
        "sphere",
        "cup1",
        "cup2",
        "cup3",
        "cup4",
        "create",
        "mailbox",
        "cylinder",
        "composite",
        "drill",
    ]
}

/// A built-in object by name.
pub fn builtin_object(name: &str) -> Result<ObjectSpec, ModelError> {
    match name {
        "spheres" => Ok(spheres()),
        "sphere" => Ok(ObjectSpec::new("sphere").sphere([0.0; 3], 0.07).mass(0.3)),
        "cup1" | "cup2" | "cup3" | "cup4" => Ok(cup(name)),
        "create" => Ok(create()),
        "mailbox" => Ok(mailbox()),
        "cylinder" => Ok(cylinder()),
        "composite" => Ok(composite()),
        "drill" => Ok(drill()),
        _ => Err(ModelError::UnknownObject {
            name: name.to_string(),
            known: builtin_object_names().join(", "),
        }),
    }
}

/// Exp 1's object: five fused spheres of radii 8, 5.5, 4.5, 4.5 and 4 cm around a central
/// one, a lumpy, clearly non-convex shape 23.5 × 21 × 19.5 cm (x × y × z); the frame's
/// origin is the centre of the largest sphere, whose bottom is at z = −0.08.
fn spheres() -> ObjectSpec {
    ObjectSpec::new("spheres")
        .sphere([0.0, 0.0, 0.0], 0.08)
        .sphere([0.075, 0.04, 0.015], 0.055)
        .sphere([-0.06, 0.05, 0.01], 0.045)
        .sphere([0.035, 0.01, 0.07], 0.045)
        .sphere([0.01, -0.075, 0.02], 0.04)
        .mass(0.5)
        .com(SPHERES_COM)
}

/// Centre of mass of `spheres` (uniform density), from `estimated_com(400)`.
const SPHERES_COM: [f64; 3] = [0.011211, 0.007611, 0.009954];

/// Wall and base thickness of the built-in cups (m).
const CUP_WALL: f64 = 0.005;
/// Mass of a built-in cup (kg): a ceramic mug.
const CUP_MASS: f64 = 0.35;

/// The built-in cups, all open, with a 5 mm wall and base (origin at the centre of the
/// base's bottom, z up the axis):
/// - `cup1`: straight, inner diameter 14 cm, 12 cm high;
/// - `cup2`: tapered, inner diameter 10 cm at the floor and 15 cm at the rim, 12 cm high;
/// - `cup3`: a bowl, half an ellipse from a 7 cm flat floor to 15 cm at the rim, 10 cm high;
/// - `cup4`: waisted, inner diameter 14 cm at the floor, 12.4 cm at 6 cm height and
///   15.2 cm at the rim, 13 cm high.
fn cup(name: &str) -> ObjectSpec {
    let (profile, height) = match name {
        "cup1" => (CupProfile::Straight { radius: 0.07 }, 0.12),
        "cup2" => (
            CupProfile::Tapered {
                bottom: 0.05,
                top: 0.075,
            },
            0.12,
        ),
        "cup3" => (
            CupProfile::Bowl {
                rim: 0.075,
                floor: 0.035,
            },
            0.10,
        ),
        _ => (
            CupProfile::Waisted {
                bottom: 0.07,
                waist: 0.062,
                top: 0.076,
                waist_height: 0.06,
            },
            0.13,
        ),
    };
    let shape = CupShape {
        profile,
        height,
        wall: CUP_WALL,
        base: CUP_WALL,
    };
    ObjectSpec::from_surface(name, Surface::Cup(shape), CUP_MASS)
}

/// An iRobot-Create-like disk, 34 cm across and 7 cm high, with a kidney-shaped dust-bin
/// pocket 4 cm deep on the −x side: between radii 8 and 14.5 cm, about 12 × 7.5 cm
/// (see [`PocketedDisk`]). Origin at the centre of the bottom face; 3.6 kg.
fn create() -> ObjectSpec {
    let disk = PocketedDisk {
        radius: 0.17,
        height: 0.07,
        depth: 0.04,
        pocket_inner: 0.08,
        pocket_outer: 0.145,
        spokes: 64,
        pocket_spokes: 4,
    };
    ObjectSpec::from_surface("create", Surface::PocketedDisk(disk), 3.6)
}

/// A curbside mailbox: 48 cm long (x), 16 cm wide (y), 23 cm high, a 15 cm box under a
/// half-cylinder of radius 8 cm, with sharp edges. Origin at the centre of the bottom face;
/// 4.5 kg.
fn mailbox() -> ObjectSpec {
    let b = ArchedBox {
        length: 0.48,
        width: 0.16,
        body_height: 0.15,
    };
    ObjectSpec::from_surface("mailbox", Surface::ArchedBox(b), 4.5)
}

/// Exp 4's first object: a cylinder of radius 3 cm and 20 cm along z, centred on the
/// origin; 0.3 kg.
fn cylinder() -> ObjectSpec {
    ObjectSpec::new("cylinder")
        .cylinder([0.0, 0.0, -0.1], [0.0, 0.0, 0.1], 0.03)
        .mass(0.3)
}

/// Exp 4's very non-convex object: a 2.2 cm-radius rod 20 cm along z carrying three balls
/// (radii 3.5, 2.8 and 2.5 cm, the last off the axis towards +y) that leave deep grooves
/// between them; 0.25 kg, centre of mass from the solid at uniform density.
fn composite() -> ObjectSpec {
    let o = ObjectSpec::new("composite")
        .cylinder([0.0, 0.0, -0.1], [0.0, 0.0, 0.1], 0.022)
        .sphere([0.004, 0.0, 0.05], 0.035)
        .sphere([-0.004, 0.0, -0.05], 0.028)
        .sphere([0.0, 0.022, 0.0], 0.025)
        .mass(0.25);
    let com = o.estimated_com(60);
    o.com(com)
}

/// Exp 4's power-drill-like object: a handle (cylinder, radius 2 cm, z from −8 to 8 cm)
/// under a horizontal body (cylinder, radius 3 cm, along x from −7 to 9 cm at z = 11 cm)
/// with a chuck in front (radius 1.5 cm, x from 9 to 13 cm) and a battery block under the
/// handle (7 × 6 × 4 cm); 1.2 kg, centre of mass from the solid at uniform density. The
/// handle is long enough for the body and the battery to clear the open hand in every
/// Exp 4 configuration.
fn drill() -> ObjectSpec {
    let o = ObjectSpec::new("drill")
        .cylinder([0.0, 0.0, -0.08], [0.0, 0.0, 0.08], 0.02)
        .cylinder([-0.07, 0.0, 0.11], [0.09, 0.0, 0.11], 0.03)
        .cylinder([0.09, 0.0, 0.11], [0.13, 0.0, 0.11], 0.015)
        .boxed([0.0, 0.0, -0.1], [0.035, 0.03, 0.02], [1.0, 0.0, 0.0, 0.0])
        .mass(1.2);
    let com = o.estimated_com(60);
    o.com(com)
}
