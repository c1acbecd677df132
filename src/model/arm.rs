//! The 7-DOF arm with KUKA LWR 4+ kinematics (NOTES.md "Robot facts").
//!
//! Frames: the base `arm_link0` is fixed at the world origin, z up. Body `arm_link{i}`
//! (i = 1..7) is moved by joint `arm_j{i}` and sits [`ARM_OFFSETS`]`[i−1]` above its parent
//! along the parent's z axis, so at q = 0 the arm is a vertical column: joint 1 at
//! z = 0.11, shoulder (joint 2) at 0.3105, joint 3 at 0.5105, elbow (joint 4) at 0.7105,
//! joint 5 at 0.9105, wrist (joint 6) at 1.1005 and joint 7 with the flange at 1.1785
//! (the origin of `arm_link7` *is* the flange; site `flange`). Axes z, −y, z, y, z, −y, z.
//!
//! Collision geometry: one capsule per link from its joint to the next one (radius 6 cm
//! for links 1–4, 5 cm for 5–6), a 2 cm flange cylinder for link 7 (a capsule would reach
//! into the palm) and a base cylinder. Masses 2.7, 2.7, 2.7, 2.7, 1.7, 1.8, 0.3 kg plus
//! 1.4 kg of base: 16 kg in all; MuJoCo computes each link's inertia from its (solid)
//! geom. Joint armature is the rotor inertia reflected through the gear (0.2 kg·m² for
//! joints 1–4, 0.1 for 5–7); damping is a small 0.5 N·m·s/rad since the controller damps
//! explicitly.
use super::body::{BodyDef, JointDef, SiteDef};
use super::primitive::Primitive;
use super::LinkPart;

/// Number of arm joints.
pub const N_ARM: usize = 7;
/// Distance of each link's origin (its joint) above its parent's, along the parent z (m).
pub const ARM_OFFSETS: [f64; N_ARM] = [0.11, 0.2005, 0.20, 0.20, 0.20, 0.19, 0.078];
/// Joint axes in the link frames.
pub const ARM_AXES: [[f64; 3]; N_ARM] = [
    [0.0, 0.0, 1.0],
    [0.0, -1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, -1.0, 0.0],
    [0.0, 0.0, 1.0],
];
/// Symmetric position limits (rad): ±170° and ±120° alternating.
pub const ARM_LIMITS: [f64; N_ARM] = {
    const A: f64 = 170.0 * std::f64::consts::PI / 180.0;
    const B: f64 = 120.0 * std::f64::consts::PI / 180.0;
    [A, B, A, B, A, B, A]
};
/// Torque limits (N·m).
pub const ARM_EFFORT: [f64; N_ARM] = [176.0, 176.0, 100.0, 100.0, 100.0, 38.0, 38.0];
/// Link masses (kg) of links 1..7.
pub const ARM_MASSES: [f64; N_ARM] = [2.7, 2.7, 2.7, 2.7, 1.7, 1.8, 0.3];
/// Mass of the fixed base `arm_link0` (kg).
pub const ARM_BASE_MASS: f64 = 1.4;
/// Reflected rotor inertia per joint (kg·m²).
pub const ARM_ARMATURE: [f64; N_ARM] = [0.2, 0.2, 0.2, 0.2, 0.1, 0.1, 0.1];
/// Viscous damping of every arm joint (N·m·s/rad).
pub const ARM_DAMPING: f64 = 0.5;
/// Capsule radii of links 1..6 (m); link 7 is the flange cylinder of radius 0.04.
const ARM_RADII: [f64; 6] = [0.06, 0.06, 0.06, 0.06, 0.05, 0.05];

/// The default initial (and rest) arm posture (rad): upper arm leaning 0.5 rad forward
/// (+x), elbow bent 1.1 rad, wrist 0.4 rad, so the hand points forward-down (2.0 rad from
/// the vertical, in the x–z plane) with the palm facing mostly downwards (palmar axis
/// (−0.42, 0, −0.91)), the `ee` site at about (0.74, 0, 0.57) m.
pub const ARM_INITIAL: [f64; N_ARM] = [0.0, -0.5, 0.0, 1.1, 0.0, -0.4, 0.0];

/// Body name of arm link `i` (0 = base, 1..7 moved by joint `i`).
pub fn arm_link_name(i: usize) -> String {
    format!("arm_link{i}")
}

/// Joint (and actuator) name of arm joint `i` (1..7).
pub fn arm_joint_name(i: usize) -> String {
    format!("arm_j{i}")
}

/// The arm's body tree, from the fixed base down to `arm_link7`, with `tool` (the hand)
/// attached rigidly to the flange.
pub(crate) fn arm_tree(tool: BodyDef) -> BodyDef {
    let id = [1.0, 0.0, 0.0, 0.0];
    let mut child = tool;
    for i in (1..=N_ARM).rev() {
        let k = i - 1;
        let mut b = BodyDef::new(arm_link_name(i), [0.0, 0.0, ARM_OFFSETS[k]], id);
        b.joint = Some(JointDef {
            name: arm_joint_name(i),
            axis: ARM_AXES[k],
            lower: -ARM_LIMITS[k],
            upper: ARM_LIMITS[k],
            effort: ARM_EFFORT[k],
            armature: ARM_ARMATURE[k],
            damping: ARM_DAMPING,
            rest: ARM_INITIAL[k],
            initial: ARM_INITIAL[k],
        });
        let geom = if i < N_ARM {
            // Up to the next joint; link 6 ends at the flange.
            Primitive::Capsule {
                from: [0.0; 3],
                to: [
                    0.0,
                    0.0,
                    ARM_OFFSETS[i] - if i == 6 { ARM_RADII[5] } else { 0.0 },
                ],
                radius: ARM_RADII[k],
            }
        } else {
            Primitive::Cylinder {
                from: [0.0, 0.0, -0.02],
                to: [0.0; 3],
                radius: 0.04,
            }
        };
        b.geoms.push((geom, ARM_MASSES[k]));
        b.part = Some(LinkPart::Arm(k));
        if i == N_ARM {
            b.sites.push(SiteDef {
                name: "flange".into(),
                pos: [0.0; 3],
                xyaxes: None,
            });
        }
        b.children.push(child);
        child = b;
    }
    let mut base = BodyDef::new(arm_link_name(0), [0.0; 3], id);
    base.geoms.push((
        Primitive::Cylinder {
            from: [0.0; 3],
            to: [0.0, 0.0, ARM_OFFSETS[0]],
            radius: 0.07,
        },
        ARM_BASE_MASS,
    ));
    base.children.push(child);
    base
}
