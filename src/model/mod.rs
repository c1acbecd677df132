//! The simulated world: MJCF for the KUKA-LWR-like arm, the Allegro-like hand variants and
//! the objects, written from published dimensions, plus the robot's structure as plain data
//! ([`RobotSpec`]) for the controller, which never sees MuJoCo.
//!
//! Files, one concept each: [`arm`] and [`hand`] hold the kinematic and inertial tables and
//! build the robot's body tree (`body.rs`), from which both the MJCF ([`world`]) and the
//! [`RobotSpec`] (`robot.rs`, built by [`robot_spec`] in `assembly.rs`) are derived; the
//! errors, [`ModelError`] and [`MeshObjectError`], are in `error.rs`; [`object`] describes objects as unions of
//! [`Primitive`]s (`primitive.rs`) with their exact surface as a [`TriMesh`] (`mesh.rs`);
//! objects whose pieces only approximate a concave shape keep an analytic [`Surface`]
//! ([`cup`], [`pocketed_disk`], [`arched_box`]) for their ground truth. A user's mesh
//! becomes an object through [`mesh_object`]: checked and repaired ([`mesh_repair`]),
//! decomposed into convex hulls for MuJoCo ([`convex_decomposition`], [`hull`]), the mesh
//! itself its truth; [`test_meshes`] generates meshes no built-in object resembles.
//! Only [`World::load`] touches MuJoCo; nothing here does file I/O.
pub mod arched_box;
pub mod arm;
mod assembly;
mod body;
pub mod convex_decomposition;
pub mod cup;
mod error;
pub mod hand;
pub mod hull;
pub mod mesh;
pub mod mesh_object;
pub mod mesh_repair;
mod mjcf;
pub mod object;
pub mod pocketed_disk;
pub mod primitive;
mod robot;
pub mod surface;
pub mod test_meshes;
pub mod world;

pub use arched_box::ArchedBox;
pub use assembly::robot_spec;
pub use convex_decomposition::{DecompositionOptions, DecompositionReport};
pub use cup::{CupProfile, CupShape};
pub use error::{MeshObjectError, ModelError};
pub use hand::{finger_count, finger_names};
pub use hull::ConvexHull;
pub use mesh::{SurfacePoint, TriMesh};
pub use mesh_object::{EmbeddedMesh, MeshObjectOptions};
pub use mesh_repair::{MeshError, MeshLimits, RepairReport};
pub use object::{builtin_object, builtin_object_names, MeshOptions, ObjectSpec};
pub use pocketed_disk::PocketedDisk;
pub use primitive::Primitive;
pub use robot::{HandKind, JointSpec, LinkPart, LinkSpec, RobotSpec};
pub use surface::Surface;
pub use world::{world_xml, world_xml_mounted, IntoObjectSpec, ObjectMount, World};
