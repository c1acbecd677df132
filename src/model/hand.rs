//! The Allegro-like right hand and its variants (NOTES.md "Robot facts").
//!
//! Palm frame (Allegro's): fingers extend along +z from the finger bases at z ≈ 0, the
//! palm box lies below them (z ∈ [−0.095, 0]), +y points from the ring finger to the
//! index finger, and **+x is the palmar direction**: the palm's inner face is the box face
//! at x = +0.0111, and positive flexion (j1–j3 about the link y axis) rotates the links'
//! z axis towards +x, i.e. curls the fingers over the palm (checked by `tests/model.rs`).
//! The thumb lies beside the palm at q = 0, along +y (radial side), slightly dorsal: its j0
//! (about −x of its base frame) swings it towards the palmar side (+x) into opposition, j1
//! turns it about its own long axis, and positive j2/j3 curl its tip towards the fingertips
//! (palm +z), the thumb's own palmar side.
//! The palm sits on the flange with the same orientation as `arm_link7`, offset so that the
//! palm box is centred on the arm axis and starts at the flange.
//!
//! Names: fingers `index`, `middle`, `ring` (`hand2`: `little`) and `thumb`, in that order
//! (the order of [`LinkPart::Finger`]); bodies `<finger>_link0..3` (abduction link,
//! proximal, middle, distal), joints `<finger>_j0..3`, site `<finger>_tip` at the centre of
//! the fingertip sphere (radius 0.012), `ee` at the middle finger's abduction joint
//! (frame: x palmar, y proximo-distal = palm +z, z = x × y = palm −y), `palm_center` and
//! `<body>_center` at the centre of each link's collision geometry.
//!
//! Geometry: palm box 0.0408 × 0.113 × 0.095 m; abduction links and the thumb's first two
//! links are boxes (Allegro's 0.0196 × 0.0275 cross-section), the other phalanxes capsules
//! of radius 0.0098 from joint to joint, the distal ones ending in the fingertip sphere.
//! Masses are the Allegro URDF's per link, the palm raised to 0.56 kg (electronics) to
//! reach the 1.1 kg total; `hand2` adds a 0.139 kg finger.
//!
//! Variants: `hand1` releases the flexion limits (j1–j3 of every finger, thumb included)
//! to ±[`RELEASED_FLEXION_LIMIT`]: phalanxes bend both ways. The joints stay *limited*
//! (at the wider range) so the simulation still cannot fold a link through its neighbour.
//! `hand2` adds a little finger at y = −0.087 (tilted +10° about x, continuing the ±5° fan
//! of index and ring) and widens the palm to y = −0.1 to carry it.
use super::body::{BodyDef, JointDef, SiteDef};
use super::primitive::Primitive;
use super::{HandKind, LinkPart};

/// Length of the abduction link, proximal, middle and distal phalanx (to the tip centre).
pub const FINGER_SEGMENTS: [f64; 4] = [0.0164, 0.054, 0.0384, 0.0267];
/// Thumb: offset of the proximal joint in the thumb base frame, then the lengths of the
/// three following segments (to the tip centre).
pub const THUMB_OFFSET: [f64; 3] = [-0.027, 0.005, 0.0399];
/// Thumb segment lengths after [`THUMB_OFFSET`].
pub const THUMB_SEGMENTS: [f64; 3] = [0.0177, 0.0514, 0.0423];
/// Fingertip sphere radius.
pub const FINGERTIP_RADIUS: f64 = 0.012;
/// Capsule radius of the phalanxes (half the 0.0196 link thickness).
pub const PHALANX_RADIUS: f64 = 0.0098;
/// Finger joint limits (j0..j3), rad.
pub const FINGER_LIMITS: [(f64, f64); 4] = [
    (-0.47, 0.47),
    (-0.196, 1.61),
    (-0.174, 1.709),
    (-0.227, 1.618),
];
/// Thumb joint limits (j0..j3), rad.
pub const THUMB_LIMITS: [(f64, f64); 4] = [
    (0.263, 1.396),
    (-0.105, 1.163),
    (-0.189, 1.644),
    (-0.162, 1.719),
];
/// `hand1`'s symmetric flexion limit (rad).
pub const RELEASED_FLEXION_LIMIT: f64 = 1.7;
/// Torque limit of every hand joint (N·m): the Allegro's motors give about 0.7 N·m.
pub const HAND_EFFORT: f64 = 0.7;
/// Reflected rotor inertia of the hand joints (kg·m²).
pub const HAND_ARMATURE: f64 = 0.001;
/// Viscous damping of the hand joints (N·m·s/rad).
pub const HAND_DAMPING: f64 = 0.005;
/// Rest flexion of every finger flexion joint (rad).
pub const REST_FLEXION: f64 = 0.3;
/// Rest posture of the thumb (j0..j3): rotated close to its lower limit (j0) and not
/// opposed (j1 = 0), lightly flexed: out of the way of the fingers in Exp 1.
pub const THUMB_REST: [f64; 4] = [0.3, 0.0, 0.3, 0.3];
/// Palm mass (kg).
pub const PALM_MASS: f64 = 0.56;
/// Link masses (abduction, proximal, middle, distal, fingertip), Allegro URDF.
const FINGER_MASSES: [f64; 5] = [0.0119, 0.065, 0.0355, 0.0096, 0.0168];
/// Thumb link masses (base, proximal, middle, distal, fingertip), Allegro URDF.
const THUMB_MASSES: [f64; 5] = [0.0176, 0.0119, 0.038, 0.0388, 0.0168];
/// Position of the palm frame in the flange (`arm_link7`) frame.
pub const PALM_POS: [f64; 3] = [0.0093, 0.0, 0.095];

/// A non-thumb finger's base in the palm frame: name, position, tilt about x (rad).
struct FingerBase {
    name: &'static str,
    pos: [f64; 3],
    tilt: f64,
}

fn deg(x: f64) -> f64 {
    x.to_radians()
}

fn finger_bases(hand: HandKind) -> Vec<FingerBase> {
    let mut v = vec![
        FingerBase {
            name: "index",
            pos: [0.0, 0.0435, -0.001542],
            tilt: deg(-5.0),
        },
        FingerBase {
            name: "middle",
            pos: [0.0, 0.0, 0.0007],
            tilt: 0.0,
        },
        FingerBase {
            name: "ring",
            pos: [0.0, -0.0435, -0.001542],
            tilt: deg(5.0),
        },
    ];
    if hand == HandKind::Hand2 {
        v.push(FingerBase {
            name: "little",
            pos: [0.0, -0.087, -0.001542],
            tilt: deg(10.0),
        });
    }
    v
}

/// Finger names in [`LinkPart::Finger`] order (the thumb last).
pub fn finger_names(hand: HandKind) -> Vec<&'static str> {
    let mut v: Vec<&'static str> = finger_bases(hand).iter().map(|b| b.name).collect();
    v.push("thumb");
    v
}

/// Number of fingers including the thumb.
pub fn finger_count(hand: HandKind) -> usize {
    finger_bases(hand).len() + 1
}

/// Half extents and centre of the palm box in the palm frame.
pub fn palm_box(hand: HandKind) -> ([f64; 3], [f64; 3]) {
    match hand {
        HandKind::Hand2 => ([-0.0093, -0.02175, -0.0475], [0.0204, 0.07825, 0.0475]),
        _ => ([-0.0093, 0.0, -0.0475], [0.0204, 0.0565, 0.0475]),
    }
}

fn z_capsule(len: f64) -> Primitive {
    Primitive::Capsule {
        from: [0.0; 3],
        to: [0.0, 0.0, len],
        radius: PHALANX_RADIUS,
    }
}

fn z_box(center: [f64; 3], half: [f64; 3]) -> Primitive {
    Primitive::Box {
        center,
        half_extents: half,
        quat: [1.0, 0.0, 0.0, 0.0],
    }
}

fn joint(name: String, axis: [f64; 3], (lower, upper): (f64, f64), rest: f64) -> JointDef {
    JointDef {
        name,
        axis,
        lower,
        upper,
        effort: HAND_EFFORT,
        armature: HAND_ARMATURE,
        damping: HAND_DAMPING,
        rest,
        initial: rest,
    }
}

/// Builds one finger as a chain of 4 bodies; `links[k]` = (pos, quat, joint axis, limits,
/// rest, geoms). The last body gets the tip site at `tip` along its z.
#[allow(clippy::type_complexity)]
#[expect(clippy::expect_used, reason = "an invariant, not input: four links")]
fn chain(
    finger: &str,
    index: usize,
    thumb: bool,
    links: [(
        [f64; 3],
        [f64; 4],
        [f64; 3],
        (f64, f64),
        f64,
        Vec<(Primitive, f64)>,
    ); 4],
    tip: f64,
) -> BodyDef {
    let mut child: Option<BodyDef> = None;
    for (seg, (pos, quat, axis, lim, rest, geoms)) in links.into_iter().enumerate().rev() {
        let mut b = BodyDef::new(format!("{finger}_link{seg}"), pos, quat);
        b.joint = Some(joint(format!("{finger}_j{seg}"), axis, lim, rest));
        b.geoms = geoms;
        b.part = Some(LinkPart::Finger {
            finger: index,
            segment: seg,
            thumb,
        });
        b.desired = !thumb && seg >= 1;
        if seg == 3 {
            b.sites.push(SiteDef {
                name: format!("{finger}_tip"),
                pos: [0.0, 0.0, tip],
                xyaxes: None,
            });
        }
        b.children.extend(child.take());
        child = Some(b);
    }
    child.expect("four links")
}

fn flexion_limits(hand: HandKind, lim: (f64, f64)) -> (f64, f64) {
    match hand {
        HandKind::Hand1 => (-RELEASED_FLEXION_LIMIT, RELEASED_FLEXION_LIMIT),
        _ => lim,
    }
}

/// The hand's body tree rooted at the palm (placed at [`PALM_POS`] in the flange frame).
pub(crate) fn hand_tree(hand: HandKind) -> BodyDef {
    let id = [1.0, 0.0, 0.0, 0.0];
    let (y, z) = ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
    let mut palm = BodyDef::new("palm", PALM_POS, id);
    let (center, half) = palm_box(hand);
    palm.geoms.push((z_box(center, half), PALM_MASS));
    palm.part = Some(LinkPart::Palm);
    let middle = [0.0, 0.0, 0.0007];
    palm.sites.push(SiteDef {
        name: "ee".into(),
        pos: middle,
        // x = palm +x (palmar), y = palm +z (towards the fingertips).
        xyaxes: Some([1.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
    });
    let [l0, l1, l2, l3] = FINGER_SEGMENTS;
    let lim = |k: usize| {
        if k == 0 {
            FINGER_LIMITS[0]
        } else {
            flexion_limits(hand, FINGER_LIMITS[k])
        }
    };
    let bases = finger_bases(hand);
    for (i, fb) in bases.iter().enumerate() {
        let h = fb.tilt / 2.0;
        let quat = [h.cos(), h.sin(), 0.0, 0.0];
        let m = FINGER_MASSES;
        let r = REST_FLEXION;
        palm.children.push(chain(
            fb.name,
            i,
            false,
            [
                (
                    fb.pos,
                    quat,
                    z,
                    lim(0),
                    0.0,
                    vec![(
                        z_box([0.0, 0.0, l0 / 2.0], [0.0098, 0.01375, l0 / 2.0]),
                        m[0],
                    )],
                ),
                (
                    [0.0, 0.0, l0],
                    id,
                    y,
                    lim(1),
                    r,
                    vec![(z_capsule(l1), m[1])],
                ),
                (
                    [0.0, 0.0, l1],
                    id,
                    y,
                    lim(2),
                    r,
                    vec![(z_capsule(l2), m[2])],
                ),
                (
                    [0.0, 0.0, l2],
                    id,
                    y,
                    lim(3),
                    r,
                    vec![
                        (z_capsule(l3), m[3]),
                        (
                            Primitive::Sphere {
                                center: [0.0, 0.0, l3],
                                radius: FINGERTIP_RADIUS,
                            },
                            m[4],
                        ),
                    ],
                ),
            ],
            l3,
        ));
    }
    let [t1, t2, t3] = THUMB_SEGMENTS;
    let tl = |k: usize| {
        if k == 0 {
            THUMB_LIMITS[0]
        } else {
            flexion_limits(hand, THUMB_LIMITS[k])
        }
    };
    let m = THUMB_MASSES;
    let tr = THUMB_REST;
    palm.children.push(chain(
        "thumb",
        bases.len(),
        true,
        [
            (
                [-0.0182, 0.019333, -0.045987],
                [0.4777, -0.5213, -0.5213, -0.4777],
                [-1.0, 0.0, 0.0],
                tl(0),
                tr[0],
                vec![(
                    z_box([-0.0179, 0.009, 0.0145], [0.0179, 0.017, 0.02275]),
                    m[0],
                )],
            ),
            (
                THUMB_OFFSET,
                id,
                z,
                tl(1),
                tr[1],
                vec![(
                    z_box([0.0, 0.0, t1 / 2.0], [0.0098, 0.01375, t1 / 2.0]),
                    m[1],
                )],
            ),
            (
                [0.0, 0.0, t1],
                id,
                y,
                tl(2),
                tr[2],
                vec![(z_capsule(t2), m[2])],
            ),
            (
                [0.0, 0.0, t2],
                id,
                y,
                tl(3),
                tr[3],
                vec![
                    (z_capsule(t3), m[3]),
                    (
                        Primitive::Sphere {
                            center: [0.0, 0.0, t3],
                            radius: FINGERTIP_RADIUS,
                        },
                        m[4],
                    ),
                ],
            ),
        ],
        t3,
    ));
    palm
}
