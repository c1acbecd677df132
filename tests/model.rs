//! The generated world against MuJoCo and the published robot dimensions: every variant
//! loads with the right numbers of joints and actuators, forward kinematics reproduces the
//! KUKA LWR 4+ offsets and the Allegro segment lengths, flexion curls towards the palmar
//! side, the robot spec's chains and joint order agree with MuJoCo's body tree, masses are
//! plausible, and the objects' ground-truth surfaces are right.
use mujoco_rs::prelude::*;
use nalgebra::{Matrix3, Vector3};
use palpate::model::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

type V3 = Vector3<f64>;

const IDENTITY: [f64; 4] = [1.0, 0.0, 0.0, 0.0];

fn world(hand: HandKind) -> World {
    World::with_object(hand, "spheres", [0.7, 0.0, 0.1], IDENTITY).unwrap()
}

fn id(m: &MjModel, obj: MjtObjBase, name: &str) -> usize {
    m.name_to_id(obj, name)
        .unwrap_or_else(|| panic!("no {obj:?} named {name}"))
}

fn body(m: &MjModel, name: &str) -> usize {
    id(m, MjtObjBase::mjOBJ_BODY, name)
}

fn site(m: &MjModel, name: &str) -> usize {
    id(m, MjtObjBase::mjOBJ_SITE, name)
}

/// Forward kinematics at `q` (robot joints, MuJoCo order).
fn fk<'m>(m: &'m MjModel, q: &[f64]) -> MjData<&'m MjModel> {
    let mut d = m.make_data();
    d.qpos_mut().copy_from_slice(q);
    d.forward();
    d
}

fn body_pos(m: &MjModel, d: &MjData<&MjModel>, name: &str) -> V3 {
    V3::from(d.xpos()[body(m, name)])
}

fn site_pos(m: &MjModel, d: &MjData<&MjModel>, name: &str) -> V3 {
    V3::from(d.site_xpos()[site(m, name)])
}

/// A site's orientation (columns = the site's axes in the world).
fn site_rot(m: &MjModel, d: &MjData<&MjModel>, name: &str) -> Matrix3<f64> {
    let r = d.site_xmat()[site(m, name)];
    Matrix3::from_row_slice(&r)
}

fn body_rot(m: &MjModel, d: &MjData<&MjModel>, name: &str) -> Matrix3<f64> {
    Matrix3::from_row_slice(&d.xmat()[body(m, name)])
}

fn zeros(m: &MjModel) -> Vec<f64> {
    vec![0.0; m.nq() as usize]
}

fn rest(spec: &RobotSpec) -> Vec<f64> {
    spec.joints.iter().map(|j| j.rest).collect()
}

#[test]
fn every_variant_loads_with_one_motor_per_joint() {
    for (hand, n) in [
        (HandKind::Allegro, 23),
        (HandKind::Hand1, 23),
        (HandKind::Hand2, 27),
    ] {
        let w = world(hand);
        let m = w.load().unwrap_or_else(|e| panic!("{hand}: {e}"));
        assert_eq!(m.njnt() as usize, n, "{hand} joints");
        assert_eq!(m.nq() as usize, n, "{hand} nq");
        assert_eq!(m.nv() as usize, n, "{hand} nv");
        assert_eq!(m.nu() as usize, n, "{hand} actuators");
        assert_eq!(w.robot.dof(), n);
        assert_eq!(w.robot.n_arm, 7);
        for (i, j) in w.robot.joints.iter().enumerate() {
            // Joint order = MuJoCo's; actuator i drives joint i with gear 1 and ±effort.
            assert_eq!(
                m.id_to_name(MjtObjBase::mjOBJ_JOINT, i),
                Some(j.name.as_str())
            );
            assert_eq!(
                m.id_to_name(MjtObjBase::mjOBJ_ACTUATOR, i),
                Some(j.name.as_str())
            );
            assert_eq!(m.actuator_trnid()[i][0] as usize, i);
            assert_eq!(m.actuator_gear()[i][0], 1.0);
            assert_eq!(m.actuator_ctrlrange()[i], [-j.effort, j.effort]);
            assert_eq!(m.jnt_range()[i], [j.lower, j.upper], "{}", j.name);
            assert!(j.lower <= j.rest && j.rest <= j.upper, "{} rest", j.name);
            assert!(j.lower <= j.initial && j.initial <= j.upper, "{}", j.name);
        }
    }
}

#[test]
fn options_and_collision_filters_are_as_documented() {
    let w = world(HandKind::Allegro);
    let m = w.load().unwrap();
    assert_eq!(m.opt().timestep, 0.001);
    assert_eq!(m.opt().gravity, [0.0, 0.0, -9.81]);
    assert_eq!(m.opt().integrator, MjtIntegrator::mjINT_IMPLICITFAST as i32);
    let object = body(&m, "object");
    let world_body = 0;
    let mut n_env = 0;
    for g in 0..m.ngeom() as usize {
        let b = m.geom_bodyid()[g] as usize;
        let env = b == object || b == world_body;
        let (ct, ca) = (m.geom_contype()[g], m.geom_conaffinity()[g]);
        if env {
            n_env += 1;
            assert_eq!((ct, ca), (1, 2), "environment geom {g}");
        } else {
            assert_eq!((ct, ca), (2, 1), "robot geom {g}");
        }
        assert_eq!(m.geom_friction()[g][0], 0.5);
    }
    assert_eq!(
        n_env,
        1 + w.object.primitives.len(),
        "floor + object pieces"
    );
    // The object is static, at its pose.
    assert_eq!(m.body_jntnum()[object], 0);
    assert_eq!(m.body_parentid()[object], 0);
    let d = fk(&m, &zeros(&m));
    assert!((body_pos(&m, &d, "object") - V3::new(0.7, 0.0, 0.1)).norm() < 1e-12);
    // Arm: armature and damping.
    for i in 0..7 {
        let expect = if i < 4 { 0.2 } else { 0.1 };
        assert_eq!(m.dof_armature()[i], expect);
        assert_eq!(m.dof_damping()[i], 0.5);
    }
    for i in 7..m.nv() as usize {
        assert_eq!(m.dof_armature()[i], 0.001);
        assert_eq!(m.dof_damping()[i], 0.005);
    }
}

#[test]
fn arm_kinematics_match_the_kuka_lwr() {
    let m = world(HandKind::Allegro).load().unwrap();
    let d = fk(&m, &zeros(&m));
    let z = [0.11, 0.3105, 0.5105, 0.7105, 0.9105, 1.1005, 1.1785];
    for (i, z) in z.iter().enumerate() {
        let p = body_pos(&m, &d, &format!("arm_link{}", i + 1));
        assert!(
            (p - V3::new(0.0, 0.0, *z)).norm() < 1e-12,
            "link {}: {p}",
            i + 1
        );
    }
    let shoulder = body_pos(&m, &d, "arm_link2");
    let elbow = body_pos(&m, &d, "arm_link4");
    let wrist = body_pos(&m, &d, "arm_link6");
    let flange = site_pos(&m, &d, "flange");
    assert!((shoulder.z - 0.3105).abs() < 1e-12);
    assert!((elbow.z - shoulder.z - 0.4).abs() < 1e-12);
    assert!((wrist.z - elbow.z - 0.39).abs() < 1e-12);
    assert!((flange.z - wrist.z - 0.078).abs() < 1e-12);
    // Axes z, −y, z, y, z, −y, z in the world at q = 0.
    let axes = [
        [0.0, 0.0, 1.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    for (i, a) in axes.iter().enumerate() {
        assert!(
            (V3::from(d.xaxis()[i]) - V3::from(*a)).norm() < 1e-12,
            "axis {i}"
        );
    }
    // Bending: q2 = 0.5 about −y tilts the upper arm towards −x; q4 = 0.7 about +y bends
    // the forearm back towards +x; the chain lengths are kept.
    let mut q = zeros(&m);
    q[1] = 0.5;
    q[3] = 0.7;
    let d = fk(&m, &q);
    let e = body_pos(&m, &d, "arm_link4");
    let expect_e = V3::new(0.0, 0.0, 0.3105) + 0.4 * V3::new(-0.5f64.sin(), 0.0, 0.5f64.cos());
    assert!((e - expect_e).norm() < 1e-12, "elbow {e}");
    let w = body_pos(&m, &d, "arm_link6");
    let expect_w = expect_e + 0.39 * V3::new(0.2f64.sin(), 0.0, 0.2f64.cos());
    assert!((w - expect_w).norm() < 1e-12, "wrist {w}");
    // Joint limits: ±170°, ±120°.
    for i in 0..7 {
        let lim = if i % 2 == 0 { 170f64 } else { 120.0 }.to_radians();
        assert!((m.jnt_range()[i][1] - lim).abs() < 1e-12);
        assert!((m.jnt_range()[i][0] + lim).abs() < 1e-12);
    }
}

/// Positions of a finger's body origins and tip in the palm frame at q = 0.
fn finger_points(m: &MjModel, d: &MjData<&MjModel>, finger: &str) -> Vec<V3> {
    let p0 = body_pos(m, d, "palm");
    let r = body_rot(m, d, "palm");
    let mut pts: Vec<V3> = (0..4)
        .map(|s| r.transpose() * (body_pos(m, d, &format!("{finger}_link{s}")) - p0))
        .collect();
    pts.push(r.transpose() * (site_pos(m, d, &format!("{finger}_tip")) - p0));
    pts
}

#[test]
fn finger_kinematics_match_the_allegro() {
    let m = world(HandKind::Hand2).load().unwrap();
    let d = fk(&m, &zeros(&m));
    let seg = [0.0164, 0.054, 0.0384, 0.0267];
    let bases = [
        ("index", [0.0, 0.0435, -0.001542]),
        ("middle", [0.0, 0.0, 0.0007]),
        ("ring", [0.0, -0.0435, -0.001542]),
        ("little", [0.0, -0.087, -0.001542]),
    ];
    for (f, base) in bases {
        let pts = finger_points(&m, &d, f);
        assert!(
            (pts[0] - V3::from(base)).norm() < 1e-12,
            "{f} base {}",
            pts[0]
        );
        for k in 0..4 {
            let l = (pts[k + 1] - pts[k]).norm();
            assert!((l - seg[k]).abs() < 1e-12, "{f} segment {k}: {l}");
        }
        // Straight fingers point along the palm's +z, fanned by their tilt about x.
        let dir = (pts[4] - pts[0]).normalize();
        assert!(dir.z > 0.98 && dir.x.abs() < 1e-12, "{f}: {dir}");
    }
    // Index and ring fan out by ±5°.
    let idx = finger_points(&m, &d, "index");
    let dir = (idx[4] - idx[1]).normalize();
    assert!((dir.y.atan2(dir.z) - 5f64.to_radians()).abs() < 1e-9);
    // Thumb.
    let pts = finger_points(&m, &d, "thumb");
    assert!((pts[0] - V3::new(-0.0182, 0.019333, -0.045987)).norm() < 1e-12);
    let thumb = [
        V3::new(-0.027, 0.005, 0.0399).norm(),
        0.0177,
        0.0514,
        0.0423,
    ];
    for k in 0..4 {
        let l = (pts[k + 1] - pts[k]).norm();
        assert!((l - thumb[k]).abs() < 1e-12, "thumb segment {k}: {l}");
    }
    // Fingertip spheres of radius 0.012 centred on the tip sites.
    for f in ["index", "middle", "ring", "little", "thumb"] {
        let b = body(&m, &format!("{f}_link3"));
        let tip = site_pos(&m, &d, &format!("{f}_tip"));
        let sphere = (0..m.ngeom() as usize)
            .find(|&g| {
                m.geom_bodyid()[g] as usize == b
                    && m.geom_type()[g] as i32 == MjtGeom::mjGEOM_SPHERE as i32
            })
            .expect("fingertip sphere");
        assert_eq!(m.geom_size()[sphere][0], 0.012);
        assert!((V3::from(d.geom_xpos()[sphere]) - tip).norm() < 1e-12);
    }
}

#[test]
fn ee_site_is_at_the_middle_finger_base_with_the_palmar_frame() {
    let m = world(HandKind::Allegro).load().unwrap();
    let d = fk(&m, &zeros(&m));
    let ee = site_pos(&m, &d, "ee");
    assert!((ee - body_pos(&m, &d, "middle_link0")).norm() < 1e-12);
    let r = site_rot(&m, &d, "ee");
    let palm = body_rot(&m, &d, "palm");
    // x = palm +x (palmar), y = palm +z (towards the fingertips), z = x × y.
    assert!((r.column(0) - palm.column(0)).norm() < 1e-12);
    assert!((r.column(1) - palm.column(2)).norm() < 1e-12);
    assert!((r.column(2) - r.column(0).cross(&r.column(1))).norm() < 1e-12);
    let to_tip = (site_pos(&m, &d, "middle_tip") - ee).normalize();
    assert!(to_tip.dot(&r.column(1)) > 0.999);
    // The palm's inner face is on the +x side: the palm box reaches further along +x of the
    // palm frame (x = 0.0111) than the finger capsules' axis (x = 0), the back (−0.0297) not.
    let g = (0..m.ngeom() as usize)
        .find(|&g| m.geom_bodyid()[g] as usize == body(&m, "palm"))
        .unwrap();
    let c = palm.transpose() * (V3::from(d.geom_xpos()[g]) - body_pos(&m, &d, "palm"));
    let half = m.geom_size()[g];
    assert!((c.x + half[0] - 0.0111).abs() < 1e-9);
    assert!((half[0] * 2.0 - 0.0408).abs() < 1e-12);
    assert!((half[1] * 2.0 - 0.113).abs() < 1e-12);
    assert!((half[2] * 2.0 - 0.095).abs() < 1e-12);
}

#[test]
fn positive_flexion_curls_towards_the_palmar_side() {
    for hand in HandKind::ALL {
        let w = world(hand);
        let m = w.load().unwrap();
        let q0 = rest(&w.robot);
        let d0 = fk(&m, &q0);
        let palmar = site_rot(&m, &d0, "ee").column(0).into_owned();
        let distal = site_rot(&m, &d0, "ee").column(1).into_owned();
        for (fi, f) in finger_names(hand).iter().enumerate() {
            let thumb = *f == "thumb";
            for k in 1..4 {
                if thumb && k == 1 {
                    continue; // the thumb's j1 is a rotation about its own axis
                }
                let j = w
                    .robot
                    .joints
                    .iter()
                    .position(|j| j.name == format!("{f}_j{k}"))
                    .unwrap();
                let mut q = q0.clone();
                q[j] += 0.2;
                let d = fk(&m, &q);
                let tip = format!("{f}_tip");
                let dp = site_pos(&m, &d, &tip) - site_pos(&m, &d0, &tip);
                // Fingers curl over the palm (+x); the thumb (lying beside the palm at
                // rest) curls towards the fingertips, its own palmar side.
                let towards = if thumb { distal } else { palmar };
                assert!(
                    dp.dot(&towards) > 0.5 * dp.norm() && dp.norm() > 1e-3,
                    "{hand} finger {fi} {f}_j{k}: {dp}"
                );
            }
        }
    }
}

#[test]
fn hand1_releases_the_flexion_limits() {
    let a = world(HandKind::Allegro).load().unwrap();
    let h = world(HandKind::Hand1).load().unwrap();
    let spec = robot_spec(HandKind::Hand1);
    for (i, j) in spec.joints.iter().enumerate().skip(7) {
        let k: usize = j.name[j.name.len() - 1..].parse().unwrap();
        let lim = if k == 0 {
            a.jnt_range()[i]
        } else {
            [-1.7, 1.7]
        };
        assert_eq!(h.jnt_range()[i], lim, "{}", j.name);
        assert!(h.jnt_limited()[i]);
        assert!(j.limited);
    }
    assert_eq!(a.jnt_range()[7 + 1], [-0.196, 1.61]);
    assert_eq!(a.jnt_range()[7 + 12], [0.263, 1.396]);
    // A phalanx can bend backwards by more than Allegro's ~0.2 rad.
    let m = &h;
    let mut q = zeros(m);
    q[7 + 2] = -1.5;
    let d = fk(m, &q);
    let dp = site_pos(m, &d, "index_tip") - body_pos(m, &d, "index_link2");
    let palmar = site_rot(m, &d, "ee").column(0).into_owned();
    assert!(dp.dot(&palmar) < -0.03, "bent backwards: {dp}");
}

#[test]
fn hand2_has_a_fifth_finger_on_a_wider_palm() {
    let w = world(HandKind::Hand2);
    let m = w.load().unwrap();
    assert_eq!(
        finger_names(HandKind::Hand2),
        ["index", "middle", "ring", "little", "thumb"]
    );
    let little: Vec<&LinkSpec> = w
        .robot
        .links
        .iter()
        .filter(|l| matches!(l.part, LinkPart::Finger { finger: 3, .. }))
        .collect();
    assert_eq!(little.len(), 4);
    assert!(little.iter().all(|l| l.name.starts_with("little_")));
    assert!(w.robot.links.iter().any(|l| matches!(
        l.part,
        LinkPart::Finger {
            finger: 4,
            thumb: true,
            ..
        }
    )));
    let d = fk(&m, &zeros(&m));
    let p = body_pos(&m, &d, "little_link0") - body_pos(&m, &d, "palm");
    assert!((p.y + 0.087).abs() < 1e-12);
    // The palm box covers the little finger's base with Allegro's 13 mm margin.
    let g = (0..m.ngeom() as usize)
        .find(|&g| m.geom_bodyid()[g] as usize == body(&m, "palm"))
        .unwrap();
    let lo = d.geom_xpos()[g][1] - m.geom_size()[g][1] - body_pos(&m, &d, "palm").y;
    assert!((lo + 0.1).abs() < 1e-9, "palm edge {lo}");
    // Same joint limits as the ring finger.
    let ring = id(&m, MjtObjBase::mjOBJ_JOINT, "ring_j1");
    let lit = id(&m, MjtObjBase::mjOBJ_JOINT, "little_j1");
    assert_eq!(m.jnt_range()[ring], m.jnt_range()[lit]);
}

#[test]
fn spec_chains_are_the_mujoco_paths_to_each_link() {
    for hand in HandKind::ALL {
        let w = world(hand);
        let m = w.load().unwrap();
        let spec = &w.robot;
        let n_fingers = finger_count(hand);
        assert_eq!(spec.links.len(), 7 + 1 + 4 * n_fingers);
        for l in &spec.links {
            let mut b = body(&m, &l.name);
            let mut path = Vec::new();
            while b != 0 {
                for j in (0..m.njnt() as usize).rev() {
                    if m.jnt_bodyid()[j] as usize == b {
                        path.push(j);
                    }
                }
                b = m.body_parentid()[b] as usize;
            }
            path.reverse();
            assert_eq!(path, l.chain, "{hand} {}", l.name);
            let desired = matches!(
                l.part,
                LinkPart::Finger {
                    thumb: false,
                    segment: 1..=3,
                    ..
                }
            );
            assert_eq!(l.desired, desired, "{}", l.name);
            // The link's own joint (all but the palm have one) moves exactly this body.
            if l.part != LinkPart::Palm {
                let j = l.parent_joint().unwrap();
                assert_eq!(m.jnt_bodyid()[j] as usize, body(&m, &l.name));
            }
        }
        assert_eq!(spec.links[7].part, LinkPart::Palm);
        assert_eq!(spec.links[7].chain, (0..7).collect::<Vec<_>>());
        for i in 0..7 {
            assert_eq!(spec.links[i].part, LinkPart::Arm(i));
            assert_eq!(spec.links[i].name, format!("arm_link{}", i + 1));
        }
        assert_eq!(spec.default_desired_links().len(), 3 * (n_fingers - 1));
    }
}

#[test]
fn center_sites_sit_at_the_centre_of_the_link_geometry() {
    let w = world(HandKind::Allegro);
    let m = w.load().unwrap();
    let d = fk(&m, &rest(&w.robot));
    for l in &w.robot.links {
        let b = body(&m, &l.name);
        let geoms: Vec<usize> = (0..m.ngeom() as usize)
            .filter(|&g| m.geom_bodyid()[g] as usize == b)
            .collect();
        let c = site_pos(&m, &d, &l.center_site);
        if geoms.len() == 1 {
            // One capsule, box or cylinder: MuJoCo's geom centre.
            let g = V3::from(d.geom_xpos()[geoms[0]]);
            assert!((c - g).norm() < 1e-12, "{}: {c} vs {g}", l.name);
        } else {
            // Distal links: capsule + tip sphere; the centre of their bounding box lies on
            // the link axis, midway between the capsule's end cap below the joint and the
            // far side of the fingertip.
            let p = body_pos(&m, &d, &l.name);
            let r = body_rot(&m, &d, &l.name);
            let local = r.transpose() * (c - p);
            let len = if l.name.starts_with("thumb") {
                0.0423
            } else {
                0.0267
            };
            let mid = (-0.0098 + len + 0.012) / 2.0;
            assert!(
                (local - V3::new(0.0, 0.0, mid)).norm() < 1e-12,
                "{}",
                l.name
            );
        }
    }
}

#[test]
fn masses_are_those_of_the_real_robot() {
    for hand in HandKind::ALL {
        let m = world(hand).load().unwrap();
        let mass = |name: &str| m.body_subtreemass()[body(&m, name)];
        let hand_mass = mass("palm");
        let arm_mass = mass("arm_link0") - hand_mass;
        assert!((arm_mass - 16.0).abs() < 0.5, "arm {arm_mass}");
        assert!(
            (hand_mass - 1.1).abs() < 0.15 * 1.1,
            "{hand}: hand {hand_mass}"
        );
    }
    let a = world(HandKind::Allegro).load().unwrap();
    let total = a.body_subtreemass()[id(&a, MjtObjBase::mjOBJ_BODY, "palm")];
    assert!((total - 1.1).abs() < 0.01, "allegro hand {total}");
}

#[test]
fn initial_posture_holds_the_palm_facing_down_in_front() {
    let w = world(HandKind::Allegro);
    let m = w.load().unwrap();
    let q: Vec<f64> = w.robot.joints.iter().map(|j| j.initial).collect();
    let d = fk(&m, &q);
    let ee = site_pos(&m, &d, "ee");
    let palmar = site_rot(&m, &d, "ee").column(0).into_owned();
    assert!(ee.x > 0.5 && ee.z > 0.4, "ee {ee}");
    assert!(palmar.z < -0.8, "palmar {palmar}");
    // Rest = initial on the arm; hand flexion 0.3; thumb near its lower j0 limit.
    for j in &w.robot.joints[..7] {
        assert_eq!(j.rest, j.initial);
    }
    for j in &w.robot.joints[7..] {
        let k: usize = j.name[j.name.len() - 1..].parse().unwrap();
        if j.name.starts_with("thumb") {
            if k == 0 {
                assert!(j.rest - j.lower < 0.1);
            }
        } else {
            assert_eq!(j.rest, if k == 0 { 0.0 } else { 0.3 });
        }
    }
}

#[test]
fn load_errors_and_missing_names_are_reported() {
    let mut w = world(HandKind::Allegro);
    w.xml = "<mujoco><worldbody><body></mujoco>".into();
    assert!(matches!(w.load(), Err(ModelError::Load(_))));
    let mut w = world(HandKind::Allegro);
    w.robot.links[0].center_site = "nowhere".into();
    assert!(matches!(
        w.load(),
        Err(ModelError::Missing { kind: "site", .. })
    ));
}

#[test]
fn unknown_object_names_are_refused_with_the_known_ones() {
    match builtin_object("teapot") {
        Err(ModelError::UnknownObject { name, known }) => {
            assert_eq!(name, "teapot");
            for n in builtin_object_names() {
                assert!(known.contains(n));
            }
        }
        other => panic!("{other:?}"),
    }
    assert!(World::with_object(HandKind::Allegro, "teapot", [0.0; 3], IDENTITY).is_err());
    for n in builtin_object_names() {
        let o = builtin_object(n).unwrap();
        assert_eq!(o.name, *n);
        World::new(HandKind::Hand2, o, [0.6, 0.0, 0.2], IDENTITY)
            .load()
            .unwrap();
    }
}

fn spheres() -> Vec<(V3, f64)> {
    builtin_object("spheres")
        .unwrap()
        .primitives
        .iter()
        .map(|p| match *p {
            Primitive::Sphere { center, radius } => (V3::from(center), radius),
            _ => panic!("spheres is made of spheres"),
        })
        .collect()
}

/// Area of a union of spheres by Monte Carlo: each sphere's area times the fraction of
/// its surface outside all the others (directions from a Fibonacci lattice, not the
/// crate's sampler).
fn union_area_monte_carlo(s: &[(V3, f64)], n: usize) -> f64 {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut area = 0.0;
    for (i, (c, r)) in s.iter().enumerate() {
        let mut outside = 0;
        for k in 0..n {
            let z = 1.0 - (2.0 * k as f64 + 1.0) / n as f64;
            let rho = (1.0 - z * z).sqrt();
            let phi = golden * k as f64;
            let p = c + *r * V3::new(rho * phi.cos(), rho * phi.sin(), z);
            if s.iter()
                .enumerate()
                .all(|(j, (cj, rj))| j == i || (p - cj).norm() >= *rj)
            {
                outside += 1;
            }
        }
        area += 4.0 * std::f64::consts::PI * r * r * outside as f64 / n as f64;
    }
    area
}

#[test]
fn spheres_is_five_fused_spheres_about_22_cm_across() {
    let s = spheres();
    assert!((4..=5).contains(&s.len()));
    let rmax = s.iter().map(|x| x.1).fold(0.0, f64::max);
    let rmin = s.iter().map(|x| x.1).fold(1.0, f64::min);
    assert!((rmax - 0.08).abs() < 0.005 && (rmin - 0.04).abs() < 0.005);
    let o = builtin_object("spheres").unwrap();
    let (lo, hi) = o.world_aabb([0.0; 3], IDENTITY);
    let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    assert!((0.2..=0.25).contains(&extent), "extent {extent}");
    // Connected: every sphere overlaps the largest.
    for (c, r) in &s[1..] {
        assert!((c - s[0].0).norm() < r + s[0].1);
    }
    // The stated centre of mass is the union's centroid.
    let com = V3::from(o.estimated_com(120));
    assert!((com - V3::from(o.com)).norm() < 1e-3, "com {com}");
}

#[test]
fn truth_mesh_area_matches_the_union_of_spheres() {
    let o = builtin_object("spheres").unwrap();
    let mesh = o.truth_mesh();
    let mc = union_area_monte_carlo(&spheres(), 200_000);
    let rel = (mesh.area() - mc).abs() / mc;
    assert!(rel < 0.02, "mesh {} vs Monte Carlo {mc}", mesh.area());
    // Much less than the spheres' total area: the overlaps were removed.
    let total: f64 = o.primitives.iter().map(|p| p.area()).sum();
    assert!(mesh.area() < 0.9 * total);
    // Vertices on one of the spheres, and at most one triangle edge (3 mm) inside the
    // union (triangles straddling an intersection curve); face centroids on the surface
    // up to the chord sag.
    for p in &mesh.vertices {
        let on = o
            .primitives
            .iter()
            .any(|q| q.signed_distance(*p).abs() < 1e-9);
        assert!(on && o.signed_distance(*p) > -0.003, "{p:?}");
    }
    for i in 0..mesh.faces.len() {
        let c = mesh.face_centroid(i);
        assert!(o.signed_distance(c).abs() < 1e-4, "{c:?}");
    }
}

/// Whether some midpoint of two surface samples lies outside the solid.
fn has_concavity(o: &ObjectSpec) -> bool {
    let s = o.sample_surface(300, 9);
    s.iter().enumerate().any(|(i, a)| {
        s[i + 1..].iter().any(|b| {
            let mid = [
                (a.pos[0] + b.pos[0]) / 2.0,
                (a.pos[1] + b.pos[1]) / 2.0,
                (a.pos[2] + b.pos[2]) / 2.0,
            ];
            o.signed_distance(mid) > 1e-3
        })
    })
}

#[test]
fn spheres_is_not_convex_and_a_single_sphere_is() {
    assert!(has_concavity(&builtin_object("spheres").unwrap()));
    assert!(!has_concavity(&builtin_object("sphere").unwrap()));
}

#[test]
fn surface_samples_are_uniform_on_the_exposed_surface_and_deterministic() {
    let o = builtin_object("spheres").unwrap();
    let a = o.sample_surface(20_000, 1);
    assert_eq!(a, o.sample_surface(20_000, 1));
    assert_ne!(a[..10], o.sample_surface(10, 2)[..]);
    assert_eq!(a.len(), 20_000);
    for s in &a {
        assert!(o.signed_distance(s.pos).abs() < 1e-9);
        let n = V3::from(s.normal);
        assert!((n.norm() - 1.0).abs() < 1e-9);
        let out = V3::from(s.pos) + 1e-4 * n;
        assert!(!o.contains([out.x, out.y, out.z]), "normal points inwards");
    }
    // Uniform by area: the share of samples on each sphere equals its exposed share of the
    // area (computed by Monte Carlo, independently of the sampler).
    let s = spheres();
    let total = union_area_monte_carlo(&s, 50_000);
    for (i, (c, r)) in s.iter().enumerate() {
        let on = a
            .iter()
            .filter(|p| ((V3::from(p.pos) - c).norm() - r).abs() < 1e-9)
            .count() as f64
            / a.len() as f64;
        let only: Vec<(V3, f64)> = s.clone();
        let exposed = {
            // Exposed area of sphere i alone = union area contribution of i.
            let mut rng = ChaCha8Rng::seed_from_u64(77 + i as u64);
            let n = 50_000;
            let mut out = 0;
            for _ in 0..n {
                let z: f64 = rng.gen_range(-1.0..1.0);
                let phi: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
                let rho = (1.0 - z * z).sqrt();
                let p = c + *r * V3::new(rho * phi.cos(), rho * phi.sin(), z);
                if only
                    .iter()
                    .enumerate()
                    .all(|(j, (cj, rj))| j == i || (p - cj).norm() >= *rj)
                {
                    out += 1;
                }
            }
            4.0 * std::f64::consts::PI * r * r * out as f64 / n as f64
        };
        assert!(
            (on - exposed / total).abs() < 0.015,
            "sphere {i}: {on} of samples vs {} of area",
            exposed / total
        );
    }
}

#[test]
fn object_pose_moves_the_geoms() {
    let o = builtin_object("spheres").unwrap();
    let half = std::f64::consts::FRAC_PI_4;
    let quat = [half.cos(), 0.0, 0.0, half.sin()]; // 90° about z
    let w = World::new(HandKind::Allegro, o.clone(), [0.5, 0.1, 0.2], quat);
    let m = w.load().unwrap();
    let d = fk(&m, &zeros(&m));
    let g = id(&m, MjtObjBase::mjOBJ_GEOM, "object_geom1");
    let Primitive::Sphere { center, .. } = o.primitives[1] else {
        panic!()
    };
    let expect = V3::new(0.5 - center[1], 0.1 + center[0], 0.2 + center[2]);
    assert!((V3::from(d.geom_xpos()[g]) - expect).norm() < 1e-12);
    let top = 0.2 + o.world_aabb([0.0; 3], IDENTITY).1[2];
    assert!((w.object_top_z() - top).abs() < 1e-12);
}

#[test]
fn robot_touches_the_object_and_floor_but_not_itself() {
    for hand in HandKind::ALL {
        let w = world(hand);
        let m = w.load().unwrap();
        // Initial posture: the base stands on the floor (both welded to the world, so not
        // collided), fingers overlap each other and the palm (robot–robot, filtered out).
        let q: Vec<f64> = w.robot.joints.iter().map(|j| j.initial).collect();
        let d = fk(&m, &q);
        assert_eq!(d.ncon(), 0, "{hand}: contacts at the initial posture");
        let mut q = q;
        for (qj, j) in q.iter_mut().zip(&w.robot.joints).skip(7) {
            *qj = j.upper; // fists overlap the palm
        }
        assert_eq!(fk(&m, &q).ncon(), 0, "{hand}: self-contacts");
    }
    // Put the object where the hand is: now there are robot–object contacts.
    let w0 = world(HandKind::Allegro);
    let m0 = w0.load().unwrap();
    let q: Vec<f64> = w0.robot.joints.iter().map(|j| j.initial).collect();
    let ee = site_pos(&m0, &fk(&m0, &q), "ee");
    let w = World::new(
        HandKind::Allegro,
        builtin_object("sphere").unwrap(),
        [ee.x, ee.y, ee.z],
        IDENTITY,
    );
    let m = w.load().unwrap();
    let d = fk(&m, &q);
    assert!(d.ncon() > 0);
    let object = body(&m, "object");
    for c in d.contact() {
        let b1 = m.geom_bodyid()[c.geom[0] as usize] as usize;
        let b2 = m.geom_bodyid()[c.geom[1] as usize] as usize;
        assert!(b1 == object || b2 == object);
        assert_eq!(c.friction[0], 0.5);
    }
}
