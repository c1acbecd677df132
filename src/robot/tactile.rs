//! Taxel readings of a robot file's tactile topics to contacts in the world frame (the
//! bridge's side) and contacts to readings (the simulated robot's side), through the patch
//! model of [`crate::bag::tactile`].
use nalgebra::Vector3;

use crate::bag::tactile::TactileMap;
use crate::model::RobotSpec;
use crate::sim::{Sim, SkinContact};

/// The contacts the readings show, with link poses from `kin` (palpate's model at the
/// measured state): one per patch above its topic's threshold, sorted by link. A reading
/// shorter than its patches (or missing) shows nothing.
pub fn contacts_from_taxels(
    maps: &[TactileMap],
    readings: &[Option<Vec<f64>>],
    robot: &RobotSpec,
    kin: &Sim,
) -> Vec<SkinContact> {
    let mut out = Vec::new();
    for (map, data) in maps.iter().zip(readings) {
        let Some(data) = data else { continue };
        if data.len() < map.len() {
            continue;
        }
        for p in &map.links {
            let Some(link) = robot.link_index(&p.link) else {
                continue;
            };
            let Some((local, force)) = p.decode(data, map.threshold) else {
                continue;
            };
            let (pos, rot) = kin.link_pose(link);
            out.push(SkinContact {
                link,
                pos: pos + rot * Vector3::from(local),
                normal: rot.column(0).into_owned(),
                force,
            });
        }
    }
    out.sort_by_key(|c| c.link);
    out
}

/// The readings each tactile topic would show for `contacts` (world frame), with link poses
/// from `sim`: every contact on a patched link spread over its patch.
pub fn taxels_from_contacts(
    maps: &[TactileMap],
    contacts: &[SkinContact],
    robot: &RobotSpec,
    sim: &Sim,
) -> Vec<Vec<f64>> {
    maps.iter()
        .map(|map| {
            let mut data = vec![0.0; map.len()];
            for c in contacts {
                let name = &robot.links[c.link].name;
                for p in map.links.iter().filter(|p| &p.link == name) {
                    let (pos, rot) = sim.link_pose(c.link);
                    let local = rot.transpose() * (c.pos - pos);
                    p.encode([local.x, local.y, local.z], c.force, &mut data);
                }
            }
            data
        })
        .collect()
}
