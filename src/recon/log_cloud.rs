//! The tactile point cloud of a run log: every logged contact ([`ContactRecord`]) as a
//! point with its normal and time, read step by step (the log is never held in memory).
//!
//! Frames: each contact is expressed in the object's frame through the pose logged at its
//! own step (`StepFrame::object_pos`/`object_quat`), so a moving object still gives one
//! consistent cloud; a step without a valid pose (zero or non-finite quaternion) falls back
//! to the header's pose. When the log has no valid object pose anywhere (a hardware log
//! without tracking), the cloud stays in the world frame ([`CloudFrame::World`]). A log
//! where some contacts have a pose and others none is an error: its cloud would mix frames.
//!
//! Normals are the logged contact normals, which point from the link into the
//! environment, i.e. *into* the object; reconstruct with
//! [`NormalOptions::reference_inward`](super::NormalOptions::reference_inward) set (as
//! [`recon_options_for_contacts`] does).
//!
//! [`ContactRecord`]: crate::log::ContactRecord
use std::path::{Path, PathBuf};

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use super::cloud::PointCloud;
use super::pipeline::ReconOptions;
use crate::log::{LogError, LogReader, RunHeader, StepFrame};

/// The frame a [`LogCloud`] is expressed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CloudFrame {
    /// The object's own frame (the frame of its ground-truth mesh).
    Object,
    /// The world frame: the log has no object pose.
    World,
}

impl CloudFrame {
    /// `object` or `world`.
    pub fn name(self) -> &'static str {
        match self {
            CloudFrame::Object => "object",
            CloudFrame::World => "world",
        }
    }
}

/// Why a log gave no cloud.
#[derive(Debug, thiserror::Error)]
pub enum LogCloudError {
    /// The log could not be opened or read from the start.
    #[error("cannot read log {}: {source}", path.display())]
    Read {
        /// The log.
        path: PathBuf,
        /// Why.
        #[source]
        source: LogError,
    },
    /// The log has no tactile contact at all.
    #[error("log {} has no tactile contact in its {steps} steps: no point cloud", path.display())]
    NoContacts {
        /// The log.
        path: PathBuf,
        /// Steps read.
        steps: u64,
    },
    /// A contact or its pose is not finite.
    #[error("log {}: step {step} has a non-finite {what}", path.display())]
    NotFinite {
        /// The log.
        path: PathBuf,
        /// The step (its `step` field).
        step: u64,
        /// `contact position`, `contact normal`, `object pose`.
        what: &'static str,
    },
    /// Some contacts come with an object pose and others without.
    #[error(
        "log {}: step {step} has no object pose (zero quaternion) while other steps have one; \
         its contacts cannot be put in the object's frame",
        path.display()
    )]
    MixedFrames {
        /// The log.
        path: PathBuf,
        /// The first step found without a pose.
        step: u64,
    },
}

/// The tactile cloud of a log, see the [module documentation](self).
#[derive(Debug)]
pub struct LogCloud {
    /// The log.
    pub path: PathBuf,
    /// One point per logged contact, in log order, with normals (into the object) and
    /// times (s).
    pub cloud: PointCloud,
    /// The frame of `cloud`.
    pub frame: CloudFrame,
    /// The run's header.
    pub header: RunHeader,
    /// Steps read.
    pub steps: u64,
    /// Damage that ended the reading early (the steps before it were used).
    pub damage: Option<LogError>,
}

/// The rotation of a logged quaternion (w, x, y, z), `None` when it is zero or not finite.
pub fn pose_rotation(q: [f64; 4]) -> Option<UnitQuaternion<f64>> {
    if !q.iter().all(|c| c.is_finite()) {
        return None;
    }
    let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    if !(n > 1e-9) {
        return None;
    }
    Some(UnitQuaternion::from_quaternion(Quaternion::new(
        q[0], q[1], q[2], q[3],
    )))
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// Builds a [`LogCloud`] one step at a time (what [`cloud_from_log`] does while streaming).
#[derive(Debug)]
pub struct LogCloudBuilder {
    path: PathBuf,
    header_pose: Option<(UnitQuaternion<f64>, Vector3<f64>)>,
    cloud: PointCloud,
    normals: Vec<[f64; 3]>,
    times: Vec<f64>,
    with_pose: Option<bool>,
    steps: u64,
}

impl LogCloudBuilder {
    /// A builder for the log `path` with header `header`.
    pub fn new(path: &Path, header: &RunHeader) -> Self {
        let header_pose = pose_rotation(header.object_quat)
            .filter(|_| header.object_pos.iter().all(|c| c.is_finite()))
            .map(|r| (r, v3(header.object_pos)));
        LogCloudBuilder {
            path: path.to_path_buf(),
            header_pose,
            cloud: PointCloud::default(),
            normals: Vec::new(),
            times: Vec::new(),
            with_pose: None,
            steps: 0,
        }
    }

    /// Adds the contacts of one step.
    pub fn add_step(&mut self, s: &StepFrame) -> Result<(), LogCloudError> {
        self.steps += 1;
        if s.contacts.is_empty() {
            return Ok(());
        }
        let step_pose = pose_rotation(s.object_quat)
            .filter(|_| s.object_pos.iter().all(|c| c.is_finite()))
            .map(|r| (r, v3(s.object_pos)));
        let pose = step_pose.or(self.header_pose);
        match (self.with_pose, pose.is_some()) {
            (None, has) => self.with_pose = Some(has),
            (Some(a), b) if a != b => {
                return Err(LogCloudError::MixedFrames {
                    path: self.path.clone(),
                    step: s.step,
                })
            }
            _ => {}
        }
        let bad = |what| LogCloudError::NotFinite {
            path: self.path.clone(),
            step: s.step,
            what,
        };
        if !s.t.is_finite() {
            return Err(bad("time"));
        }
        for c in &s.contacts {
            if !c.pos.iter().all(|x| x.is_finite()) {
                return Err(bad("contact position"));
            }
            if !c.normal.iter().all(|x| x.is_finite()) {
                return Err(bad("contact normal"));
            }
            let (p, n) = match &pose {
                Some((rot, trans)) => {
                    let inv = rot.inverse();
                    (inv * (v3(c.pos) - trans), inv * v3(c.normal))
                }
                None => (v3(c.pos), v3(c.normal)),
            };
            self.cloud.points.push([p.x, p.y, p.z]);
            self.normals.push([n.x, n.y, n.z]);
            self.times.push(s.t);
        }
        Ok(())
    }

    /// The cloud so far; [`LogCloudError::NoContacts`] if it is empty.
    pub fn finish(
        mut self,
        header: RunHeader,
        damage: Option<LogError>,
    ) -> Result<LogCloud, LogCloudError> {
        if self.cloud.is_empty() {
            return Err(LogCloudError::NoContacts {
                path: self.path,
                steps: self.steps,
            });
        }
        self.cloud.normals = Some(self.normals);
        self.cloud.times = Some(self.times);
        Ok(LogCloud {
            path: self.path,
            cloud: self.cloud,
            frame: if self.with_pose == Some(true) {
                CloudFrame::Object
            } else {
                CloudFrame::World
            },
            header,
            steps: self.steps,
            damage,
        })
    }
}

/// Streams the log at `path` into its tactile cloud (see the [module documentation](self)).
/// A damaged log (truncated, corrupt) keeps the contacts before the damage, reported in
/// [`LogCloud::damage`].
pub fn cloud_from_log(path: &Path) -> Result<LogCloud, LogCloudError> {
    let mut reader = LogReader::open(path).map_err(|source| LogCloudError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let header = reader.header().clone();
    let mut builder = LogCloudBuilder::new(path, &header);
    let mut damage = None;
    while let Some(step) = reader.next_step() {
        match step {
            Ok(s) => builder.add_step(&s)?,
            Err(e) => {
                damage = Some(e);
                break;
            }
        }
    }
    builder.finish(header, damage)
}

/// [`ReconOptions`] for a cloud of logged contacts: the default options with
/// `normals.reference_inward` set, since contact normals point into the object.
pub fn recon_options_for_contacts() -> ReconOptions {
    let mut o = ReconOptions::default();
    o.normals.reference_inward = true;
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::ContactRecord;

    fn header(quat: [f64; 4]) -> RunHeader {
        RunHeader {
            program: "palpate".into(),
            version: String::new(),
            scenario: "test".into(),
            controller: String::new(),
            hand: String::new(),
            object: "sphere".into(),
            seed: 0,
            dt: 0.001,
            duration: 1.0,
            options_toml: String::new(),
            robot_json: String::new(),
            model_xml: String::new(),
            task_json: String::new(),
            object_pos: [1.0, 0.0, 0.0],
            object_quat: quat,
        }
    }

    fn step(i: u64, pos: [f64; 3], quat: [f64; 4], contact: [f64; 3]) -> StepFrame {
        StepFrame {
            step: i,
            t: i as f64 * 0.001,
            object_pos: pos,
            object_quat: quat,
            contacts: vec![ContactRecord {
                link: 0,
                link_name: "l".into(),
                pos: contact,
                normal: [0.0, 0.0, -1.0],
                force: 0.5,
                desired: true,
            }],
            ..StepFrame::default()
        }
    }

    #[test]
    fn contacts_go_to_the_object_frame_of_their_step() {
        let h = header([1.0, 0.0, 0.0, 0.0]);
        let mut b = LogCloudBuilder::new(Path::new("x.mcap"), &h);
        // Object turned 90° about z and moved to (0, 2, 0); contact at world (0, 3, 0)
        // is object (1, 0, 0); normal world -z stays -z.
        let s = std::f64::consts::FRAC_1_SQRT_2;
        b.add_step(&step(0, [0.0, 2.0, 0.0], [s, 0.0, 0.0, s], [0.0, 3.0, 0.0]))
            .unwrap_or_else(|e| panic!("{e}"));
        // No step pose: the header's (identity at (1, 0, 0)).
        b.add_step(&step(1, [0.0; 3], [0.0; 4], [1.5, 0.0, 0.0]))
            .unwrap_or_else(|e| panic!("{e}"));
        let c = b.finish(h, None).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.frame, CloudFrame::Object);
        let p = c.cloud.points[0];
        assert!((p[0] - 1.0).abs() < 1e-12 && p[1].abs() < 1e-12 && p[2].abs() < 1e-12);
        let p = c.cloud.points[1];
        assert!((p[0] - 0.5).abs() < 1e-12);
        assert_eq!(c.cloud.times, Some(vec![0.0, 0.001]));
        let n = c.cloud.normals.as_ref().map(|n| n[0]).unwrap_or_default();
        assert!((n[2] + 1.0).abs() < 1e-12);
    }

    #[test]
    fn no_pose_is_the_world_frame_and_mixed_poses_are_an_error() {
        let h = header([0.0; 4]);
        let mut b = LogCloudBuilder::new(Path::new("x.mcap"), &h);
        b.add_step(&step(0, [5.0; 3], [0.0; 4], [1.0, 2.0, 3.0]))
            .unwrap_or_else(|e| panic!("{e}"));
        let c = b.finish(h.clone(), None).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.frame, CloudFrame::World);
        assert_eq!(c.cloud.points, vec![[1.0, 2.0, 3.0]]);

        let mut b = LogCloudBuilder::new(Path::new("x.mcap"), &h);
        b.add_step(&step(0, [0.0; 3], [1.0, 0.0, 0.0, 0.0], [1.0, 2.0, 3.0]))
            .unwrap_or_else(|e| panic!("{e}"));
        let e = b.add_step(&step(1, [0.0; 3], [0.0; 4], [1.0, 2.0, 3.0]));
        assert!(
            matches!(e, Err(LogCloudError::MixedFrames { step: 1, .. })),
            "{e:?}"
        );

        let b = LogCloudBuilder::new(Path::new("empty.mcap"), &h);
        let e = b
            .finish(h, None)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(
            e.contains("empty.mcap") && e.contains("no tactile contact"),
            "{e}"
        );
    }
}
