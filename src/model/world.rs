//! The whole simulated world as MJCF: options, the floor, the robot (arm + hand) and the
//! object, plus one motor per robot joint; and [`World`], which keeps the MJCF together
//! with the plain-data descriptions it was generated from and loads it into MuJoCo.
//!
//! Choices (MuJoCo defaults otherwise):
//! - `timestep` 1 ms (the controller's rate), gravity −9.81 z, `implicitfast` integrator
//!   (stable with the joint damping and stiff contacts at this step).
//! - Collision filtering: robot geoms `contype=2 conaffinity=1`, environment geoms (floor,
//!   object) `contype=1 conaffinity=2`. MuJoCo collides two geoms when
//!   `(contype₁ & conaffinity₂) | (contype₂ & conaffinity₁)` is non-zero, so the robot
//!   touches the environment but never itself, and objects never each other. The static
//!   object and the floor are both welded to the world and are not collided anyway.
//! - Sliding friction 0.5 on *every* geom (torsional 0.005, rolling 0.0001: MuJoCo's
//!   defaults). MuJoCo combines two geoms' friction by the maximum, so the robot's geoms
//!   must carry 0.5 too for robot–object contacts to have μ = 0.5 (the Grasp Wrench Space
//!   metrics use the same μ).
//! - The object is a body named `object` without a joint (static) at the given world pose,
//!   its geoms named `object_geom<k>` (a user mesh object's convex hulls are `mesh` geoms on
//!   the `mesh` assets `object_hull<k>`); for grasping it may instead be a free body
//!   ([`ObjectMount::Free`]) that the driver holds with a spring.
use super::assembly::{robot_spec, robot_tree};
use super::body::BodyDef;
use super::mjcf::{ind, v3, v4};
use super::object::{builtin_object, ObjectSpec};
use super::{HandKind, ModelError, RobotSpec};
use mujoco_rs::prelude::{MjModel, MjModelError, MjtObjBase};
use std::fmt::Write;

/// Sliding friction coefficient of every geom.
pub const FRICTION: f64 = 0.5;
/// Simulation time step (s).
pub const TIMESTEP: f64 = 0.001;

/// The MJCF of the world with the given hand and the object at `object_pos` with
/// orientation `object_quat` (`(w, x, y, z)`, world frame).
pub fn world_xml(
    hand: HandKind,
    object: &ObjectSpec,
    object_pos: [f64; 3],
    object_quat: [f64; 4],
) -> String {
    world_xml_mounted(hand, object, object_pos, object_quat, ObjectMount::Static)
}

/// How the object is attached to the world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ObjectMount {
    /// Welded to the world (exploration).
    #[default]
    Static,
    /// A free body (a `freejoint` named `object_free`) with the object's mass, centre of
    /// mass and inertia at uniform density; the driver holds it with a spring (grasping).
    Free,
}

/// [`world_xml`] with a choice of [`ObjectMount`].
pub fn world_xml_mounted(
    hand: HandKind,
    object: &ObjectSpec,
    object_pos: [f64; 3],
    object_quat: [f64; 4],
    mount: ObjectMount,
) -> String {
    let robot = robot_tree(hand);
    let mut x = String::new();
    let _ = writeln!(x, r#"<mujoco model="palpate_{}">"#, hand.name());
    let _ = writeln!(x, r#"  <compiler angle="radian" autolimits="true"/>"#);
    let _ = writeln!(
        x,
        r#"  <option timestep="{TIMESTEP}" gravity="0 0 -9.81" integrator="implicitfast"/>"#
    );
    let _ = writeln!(x, "  <default>");
    let _ = writeln!(
        x,
        r#"    <geom friction="{FRICTION} 0.005 0.0001"/>
    <default class="robot">
      <geom contype="2" conaffinity="1" rgba="0.7 0.7 0.75 1"/>
    </default>
    <default class="env">
      <geom contype="1" conaffinity="2" rgba="0.8 0.6 0.3 1"/>
    </default>
  </default>"#
    );
    write_assets(&mut x, object);
    let _ = writeln!(x, "  <worldbody>");
    let _ = writeln!(
        x,
        r#"    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" class="env" type="plane" size="3 3 0.05" rgba="0.9 0.9 0.9 1"/>"#
    );
    write_robot(&mut x, &robot);
    write_object(&mut x, object, object_pos, object_quat, mount);
    let _ = writeln!(x, "  </worldbody>");
    let _ = writeln!(x, "  <actuator>");
    robot.write_actuators(&mut x, 2);
    let _ = writeln!(x, "  </actuator>");
    let _ = writeln!(x, "</mujoco>");
    x
}

/// The object's convex hulls as `mesh` assets `object_hull<k>` (nothing for an object
/// without hulls, so that the MJCF of the built-in objects is unchanged).
fn write_assets(x: &mut String, object: &ObjectSpec) {
    if object.hulls.is_empty() {
        return;
    }
    let _ = writeln!(x, "  <asset>");
    for (k, h) in object.hulls.iter().enumerate() {
        let _ = writeln!(x, "    {}", h.mjcf_asset(&format!("object_hull{k}")));
    }
    let _ = writeln!(x, "  </asset>");
}

fn write_robot(x: &mut String, robot: &BodyDef) {
    // The robot's bodies all get the `robot` default class through `childclass`.
    let _ = writeln!(x, r#"    <frame childclass="robot">"#);
    robot.write_mjcf(x, 3);
    let _ = writeln!(x, "    </frame>");
}

fn write_object(
    x: &mut String,
    object: &ObjectSpec,
    pos: [f64; 3],
    quat: [f64; 4],
    mount: ObjectMount,
) {
    let i = ind(2);
    let _ = writeln!(
        x,
        r#"{i}<body name="object" pos="{}" quat="{}" childclass="env">"#,
        v3(pos),
        v4(quat)
    );
    if mount == ObjectMount::Free {
        let j = object.estimated_inertia(40);
        let _ = writeln!(x, r#"{i}  <freejoint name="object_free"/>"#);
        let _ = writeln!(
            x,
            r#"{i}  <inertial pos="{}" mass="{}" fullinertia="{} {} {} {} {} {}"/>"#,
            v3(object.com),
            object.mass,
            j[0][0],
            j[1][1],
            j[2][2],
            j[0][1],
            j[0][2],
            j[1][2]
        );
    }
    for (k, p) in object.primitives.iter().enumerate() {
        let _ = writeln!(
            x,
            r#"{i}  <geom name="object_geom{k}" {}/>"#,
            p.mjcf_attrs()
        );
    }
    let n = object.primitives.len();
    for k in 0..object.hulls.len() {
        let _ = writeln!(
            x,
            r#"{i}  <geom name="object_geom{}" type="mesh" mesh="object_hull{k}"/>"#,
            n + k
        );
    }
    let _ = writeln!(x, r#"{i}  <site name="object_origin" size="0.004"/>"#);
    let _ = writeln!(x, "{i}</body>");
}

/// Something that names or is an object: a built-in name or an [`ObjectSpec`].
pub trait IntoObjectSpec {
    /// Resolves to an object.
    fn into_object_spec(self) -> Result<ObjectSpec, ModelError>;
}

impl IntoObjectSpec for ObjectSpec {
    fn into_object_spec(self) -> Result<ObjectSpec, ModelError> {
        Ok(self)
    }
}

impl IntoObjectSpec for &ObjectSpec {
    fn into_object_spec(self) -> Result<ObjectSpec, ModelError> {
        Ok(self.clone())
    }
}

impl IntoObjectSpec for &str {
    fn into_object_spec(self) -> Result<ObjectSpec, ModelError> {
        builtin_object(self)
    }
}

impl IntoObjectSpec for &String {
    fn into_object_spec(self) -> Result<ObjectSpec, ModelError> {
        builtin_object(self)
    }
}

/// A world: its MJCF and what it was made from.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    /// The MJCF text.
    pub xml: String,
    /// The robot's structure.
    pub robot: RobotSpec,
    /// The object.
    pub object: ObjectSpec,
    /// The object's position in the world (m).
    pub object_pos: [f64; 3],
    /// The object's orientation in the world `(w, x, y, z)`.
    pub object_quat: [f64; 4],
    /// How the object is attached.
    pub mount: ObjectMount,
}

impl World {
    /// The world with the given hand and object at the given world pose.
    pub fn new(
        hand: HandKind,
        object: ObjectSpec,
        object_pos: [f64; 3],
        object_quat: [f64; 4],
    ) -> World {
        World {
            xml: world_xml(hand, &object, object_pos, object_quat),
            robot: robot_spec(hand),
            object,
            object_pos,
            object_quat,
            mount: ObjectMount::Static,
        }
    }

    /// The same world with the object attached as `mount` (the MJCF is regenerated).
    pub fn mounted(mut self, mount: ObjectMount) -> World {
        self.xml = world_xml_mounted(
            self.robot.hand,
            &self.object,
            self.object_pos,
            self.object_quat,
            mount,
        );
        self.mount = mount;
        self
    }

    /// The same for an object given by built-in name or as an [`ObjectSpec`]; fails only
    /// for an unknown name.
    pub fn with_object(
        hand: HandKind,
        object: impl IntoObjectSpec,
        object_pos: [f64; 3],
        object_quat: [f64; 4],
    ) -> Result<World, ModelError> {
        Ok(World::new(
            hand,
            object.into_object_spec()?,
            object_pos,
            object_quat,
        ))
    }

    /// The object's world axis-aligned bounding box `(min, max)`.
    pub fn object_aabb(&self) -> ([f64; 3], [f64; 3]) {
        self.object.world_aabb(self.object_pos, self.object_quat)
    }

    /// Height of the object's highest point in the world (m).
    pub fn object_top_z(&self) -> f64 {
        self.object_aabb().1[2]
    }

    /// Loads the MJCF into MuJoCo and checks that every joint, actuator, body and site the
    /// robot spec names exists ([`ModelError::Missing`] otherwise).
    pub fn load(&self) -> Result<MjModel, ModelError> {
        let model = MjModel::from_xml_string(&self.xml).map_err(|e| match e {
            MjModelError::LoadFailed(msg) => ModelError::Load(msg),
            other => ModelError::Load(other.to_string()),
        })?;
        check_names(&model, &self.robot)?;
        Ok(model)
    }
}

/// Checks that `model` has everything `robot` names.
pub fn check_names(model: &MjModel, robot: &RobotSpec) -> Result<(), ModelError> {
    let need = |obj: MjtObjBase, kind: &'static str, name: &str| {
        model
            .name_to_id(obj, name)
            .map(|_| ())
            .ok_or_else(|| ModelError::Missing {
                kind,
                name: name.to_string(),
            })
    };
    for j in &robot.joints {
        need(MjtObjBase::mjOBJ_JOINT, "joint", &j.name)?;
        need(MjtObjBase::mjOBJ_ACTUATOR, "actuator", &j.name)?;
    }
    for l in &robot.links {
        need(MjtObjBase::mjOBJ_BODY, "body", &l.name)?;
        need(MjtObjBase::mjOBJ_SITE, "site", &l.center_site)?;
    }
    need(MjtObjBase::mjOBJ_SITE, "site", &robot.ee_site)?;
    need(MjtObjBase::mjOBJ_BODY, "body", "object")?;
    Ok(())
}
