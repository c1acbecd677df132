//! Exact surfaces of objects whose collision pieces only approximate them (or whose union
//! of pieces would give a ragged mesh): the object keeps the analytic description, which
//! yields both the ground-truth triangle mesh at any resolution and the convex collision
//! pieces.
use super::arched_box::ArchedBox;
use super::cup::CupShape;
use super::mesh::TriMesh;
use super::pocketed_disk::PocketedDisk;
use super::primitive::Primitive;
use serde::{Deserialize, Serialize};

/// An analytic object surface.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Surface {
    /// An open cup ([`CupShape`]).
    Cup(CupShape),
    /// A disk with a pocket near the rim ([`PocketedDisk`]).
    PocketedDisk(PocketedDisk),
    /// A box with an arched top ([`ArchedBox`]).
    ArchedBox(ArchedBox),
}

impl Surface {
    /// The exact surface as a closed, outward-facing mesh with edges at most about
    /// `max_edge`; every vertex lies on the surface.
    pub fn mesh(&self, max_edge: f64) -> TriMesh {
        match self {
            Surface::Cup(c) => c.mesh(max_edge),
            Surface::PocketedDisk(d) => d.mesh(max_edge),
            Surface::ArchedBox(b) => b.mesh(max_edge),
        }
    }

    /// The convex collision pieces.
    pub fn primitives(&self) -> Vec<Primitive> {
        match self {
            Surface::Cup(c) => c.primitives(),
            Surface::PocketedDisk(d) => d.primitives(),
            Surface::ArchedBox(b) => b.primitives(),
        }
    }
}
