//! The whole robot: the arm's body tree with the hand's on its flange ([`robot_tree`]), and
//! the plain-data structure derived from it ([`robot_spec`]), the same tree the MJCF is
//! written from.
use super::arm::{arm_tree, N_ARM};
use super::body::BodyDef;
use super::hand::hand_tree;
use super::robot::{HandKind, JointSpec, LinkSpec, RobotSpec};

/// The full robot's body tree: the arm with the hand on its flange.
pub(crate) fn robot_tree(hand: HandKind) -> BodyDef {
    arm_tree(hand_tree(hand))
}

/// The structure of the robot with the given hand, derived from the same body tree as the
/// MJCF: joints in MuJoCo's order (7 arm joints, then per finger j0..j3, thumb last), links
/// = 7 arm links, the palm, then every finger link (finger by finger, proximal to distal).
pub fn robot_spec(hand: HandKind) -> RobotSpec {
    let tree = robot_tree(hand);
    let joints = tree
        .joints()
        .into_iter()
        .map(|j| JointSpec {
            name: j.name.clone(),
            lower: j.lower,
            upper: j.upper,
            limited: true,
            effort: j.effort,
            rest: j.rest,
            initial: j.initial,
        })
        .collect();
    let mut links = Vec::new();
    tree.walk(&mut |b, chain| {
        if let Some(part) = b.part {
            links.push(LinkSpec {
                name: b.name.clone(),
                part,
                chain: chain.to_vec(),
                center_site: b.center_site(),
                desired: b.desired,
            });
        }
    });
    RobotSpec {
        hand,
        joints,
        links,
        ee_site: "ee".to_string(),
        n_arm: N_ARM,
    }
}
