//! A box with a half-cylinder on top (the `mailbox` object): sharp edges, a flat bottom and
//! flat ends, the arch as wide as the box. Its exact surface is the arch profile extruded
//! along x; its collision pieces are a box and a cylinder whose lower half lies inside the
//! box, so their union is exactly the solid.
//!
//! Frame: origin at the centre of the bottom face, x along the length, z up. The solid is
//! `|x| ≤ length/2`, `|y| ≤ width/2`, `0 ≤ z`, below the arch of radius `width/2` centred
//! on the line `z = body_height`, `y = 0`.
use super::mesh::TriMesh;
use super::primitive::Primitive;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A box with an arched top (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArchedBox {
    /// Length along x (m).
    pub length: f64,
    /// Width along y, the arch's diameter (m).
    pub width: f64,
    /// Height of the straight sides; the top is at `body_height + width/2` (m).
    pub body_height: f64,
}

impl ArchedBox {
    /// Overall height (m).
    pub fn total_height(&self) -> f64 {
        self.body_height + self.width / 2.0
    }

    /// The cross-section outline `[(y, z)]`, counter-clockwise seen from +x, edges at most
    /// `max_edge`.
    fn outline(&self, max_edge: f64) -> Vec<[f64; 2]> {
        let steps = |len: f64| ((len / max_edge).ceil() as usize).max(1);
        let (a, hb) = (self.width / 2.0, self.body_height);
        let mut p = Vec::new();
        let n = steps(2.0 * a);
        p.extend((0..n).map(|k| [-a + 2.0 * a * k as f64 / n as f64, 0.0]));
        let n = steps(hb);
        p.extend((0..n).map(|k| [a, hb * k as f64 / n as f64]));
        let n = steps(PI * a).max(2);
        p.extend((0..n).map(|k| {
            let t = PI * k as f64 / n as f64;
            [a * t.cos(), hb + a * t.sin()]
        }));
        let n = steps(hb);
        p.extend((0..n).map(|k| [-a, hb * (1.0 - k as f64 / n as f64)]));
        p
    }

    /// The exact surface, closed and outward-facing, edges at most about `max_edge`.
    pub fn mesh(&self, max_edge: f64) -> TriMesh {
        let outline = self.outline(max_edge);
        let nx = ((self.length / max_edge).ceil() as usize).max(1);
        let mut m = TriMesh::default();
        let loops: Vec<Vec<u32>> = (0..=nx)
            .map(|k| {
                let x = -self.length / 2.0 + self.length * k as f64 / nx as f64;
                outline
                    .iter()
                    .map(|q| m.push_vertex([x, q[0], q[1]]))
                    .collect()
            })
            .collect();
        for k in 0..nx {
            m.strip(&loops[k], &loops[k + 1], true);
        }
        let rings = ((self.total_height() / max_edge).ceil() as usize).max(1);
        let zc = self.total_height() / 2.0;
        m.fill_star(&loops[nx], [self.length / 2.0, 0.0, zc], rings);
        let rev: Vec<u32> = loops[0].iter().rev().copied().collect();
        m.fill_star(&rev, [-self.length / 2.0, 0.0, zc], rings);
        m
    }

    /// The collision pieces: the box below `body_height` and the full cylinder of the arch.
    pub fn primitives(&self) -> Vec<Primitive> {
        let (l, a, hb) = (self.length / 2.0, self.width / 2.0, self.body_height);
        vec![
            Primitive::Box {
                center: [0.0, 0.0, hb / 2.0],
                half_extents: [l, a, hb / 2.0],
                quat: [1.0, 0.0, 0.0, 0.0],
            },
            Primitive::Cylinder {
                from: [-l, 0.0, hb],
                to: [l, 0.0, hb],
                radius: a,
            },
        ]
    }
}
