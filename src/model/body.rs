//! The robot as a tree of bodies: the one description from which both the MJCF
//! ([`BodyDef::write_mjcf`]) and the plain-data [`RobotSpec`](super::RobotSpec) are derived,
//! so the two cannot disagree about joint order, chains or names.
//!
//! MuJoCo numbers joints in depth-first order of the XML body tree; [`BodyDef::joints`]
//! walks the tree in the same order.
use super::mjcf::{f, ind, v3, v4};
use super::primitive::{bbox_center, Primitive};
use super::LinkPart;
use std::fmt::Write;

/// The hinge joint that moves a body relative to its parent (one per body at most).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct JointDef {
    /// Joint and actuator name.
    pub name: String,
    /// Axis in the body frame.
    pub axis: [f64; 3],
    /// Lower limit (rad).
    pub lower: f64,
    /// Upper limit (rad).
    pub upper: f64,
    /// Torque limit of the motor (N·m).
    pub effort: f64,
    /// Reflected rotor inertia (kg·m²).
    pub armature: f64,
    /// Viscous damping (N·m·s/rad).
    pub damping: f64,
    /// Rest posture (rad).
    pub rest: f64,
    /// Initial posture (rad).
    pub initial: f64,
}

/// A site: a named frame on a body.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SiteDef {
    pub name: String,
    pub pos: [f64; 3],
    /// MJCF `xyaxes` (the site's x and y axes in the body frame), if not aligned.
    pub xyaxes: Option<[f64; 6]>,
}

/// One body of the robot.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct BodyDef {
    pub name: String,
    /// Position in the parent frame.
    pub pos: [f64; 3],
    /// Orientation in the parent frame `(w, x, y, z)`.
    pub quat: [f64; 4],
    pub joint: Option<JointDef>,
    /// Collision geoms with their masses (kg); MuJoCo derives the body's inertia from them.
    pub geoms: Vec<(Primitive, f64)>,
    pub sites: Vec<SiteDef>,
    /// `Some` for a sensorised link (gets a `<name>_center` site).
    pub part: Option<LinkPart>,
    /// Whether Exp 1 puts a desired contact point on this link.
    pub desired: bool,
    pub children: Vec<BodyDef>,
}

impl BodyDef {
    /// A body with no joint, geoms, sites or children.
    pub fn new(name: impl Into<String>, pos: [f64; 3], quat: [f64; 4]) -> Self {
        BodyDef {
            name: name.into(),
            pos,
            quat,
            joint: None,
            geoms: Vec::new(),
            sites: Vec::new(),
            part: None,
            desired: false,
            children: Vec::new(),
        }
    }

    /// Name of the site at the centre of the collision geometry.
    pub fn center_site(&self) -> String {
        format!("{}_center", self.name)
    }

    /// Centre of the bounding box of the collision geoms, in the body frame.
    pub fn geometric_center(&self) -> [f64; 3] {
        let prims: Vec<Primitive> = self.geoms.iter().map(|g| g.0).collect();
        bbox_center(&prims)
    }

    /// Depth-first walk: `visit(body, joints from the root to the body inclusive)`, where
    /// joints are numbered in MuJoCo's order.
    pub fn walk<'a>(&'a self, visit: &mut impl FnMut(&'a BodyDef, &[usize])) {
        fn rec<'a>(
            b: &'a BodyDef,
            chain: &mut Vec<usize>,
            next: &mut usize,
            visit: &mut impl FnMut(&'a BodyDef, &[usize]),
        ) {
            let pushed = b.joint.is_some();
            if pushed {
                chain.push(*next);
                *next += 1;
            }
            visit(b, chain);
            for c in &b.children {
                rec(c, chain, next, visit);
            }
            if pushed {
                chain.pop();
            }
        }
        rec(self, &mut Vec::new(), &mut 0, visit);
    }

    /// The joints of the tree in MuJoCo's order.
    pub fn joints(&self) -> Vec<&JointDef> {
        let mut out = Vec::new();
        self.walk(&mut |b, _| out.extend(b.joint.as_ref()));
        out
    }

    /// Writes the `<body>` element and its subtree at indentation `depth`.
    pub fn write_mjcf(&self, out: &mut String, depth: usize) {
        let i = ind(depth);
        let _ = writeln!(
            out,
            r#"{i}<body name="{}" pos="{}" quat="{}">"#,
            self.name,
            v3(self.pos),
            v4(self.quat)
        );
        let i1 = ind(depth + 1);
        if let Some(j) = &self.joint {
            let _ = writeln!(
                out,
                r#"{i1}<joint name="{}" type="hinge" axis="{}" limited="true" range="{} {}" armature="{}" damping="{}"/>"#,
                j.name,
                v3(j.axis),
                f(j.lower),
                f(j.upper),
                f(j.armature),
                f(j.damping)
            );
        }
        for (k, (prim, mass)) in self.geoms.iter().enumerate() {
            let _ = writeln!(
                out,
                r#"{i1}<geom name="{}_geom{k}" {} mass="{}"/>"#,
                self.name,
                prim.mjcf_attrs(),
                f(*mass)
            );
        }
        if self.part.is_some() {
            let _ = writeln!(
                out,
                r#"{i1}<site name="{}" pos="{}" size="0.004" rgba="0 0.8 0 1"/>"#,
                self.center_site(),
                v3(self.geometric_center())
            );
        }
        for s in &self.sites {
            let axes = s
                .xyaxes
                .map(|a| {
                    format!(
                        r#" xyaxes="{} {}""#,
                        v3([a[0], a[1], a[2]]),
                        v3([a[3], a[4], a[5]])
                    )
                })
                .unwrap_or_default();
            let _ = writeln!(
                out,
                r#"{i1}<site name="{}" pos="{}"{axes} size="0.004" rgba="0.8 0 0 1"/>"#,
                s.name,
                v3(s.pos)
            );
        }
        for c in &self.children {
            c.write_mjcf(out, depth + 1);
        }
        let _ = writeln!(out, "{i}</body>");
    }

    /// Writes one `<motor>` per joint of the subtree, in joint order.
    pub fn write_actuators(&self, out: &mut String, depth: usize) {
        let i = ind(depth);
        for j in self.joints() {
            let _ = writeln!(
                out,
                r#"{i}<motor name="{0}" joint="{0}" gear="1" ctrllimited="true" ctrlrange="{1} {2}"/>"#,
                j.name,
                f(-j.effort),
                f(j.effort)
            );
        }
    }
}
