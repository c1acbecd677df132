//! Protobuf encoding of the per-step channels ([`topic::STEP`], [`topic::DYNAMICS`],
//! [`topic::REPLAY`]): the wire messages, their conversions from and to the records of
//! [`super::frame`], and the `FileDescriptorSet` stored in the log as each channel's schema.
//!
//! The messages are plain `prost` structs (no `protoc` at build time); the descriptor is
//! built here field by field from the same table of names, numbers and types, and a test
//! checks both against each other by encoding every field. Floats are `double`, so
//! non-finite values (a diverged run) travel as they are, bit for bit. Fixed-size vectors
//! (positions, quaternions) are `repeated double` of the documented length; a message whose
//! lengths differ fails to decode with the field named.
//!
//! This module must not decide what is logged or read files: it only turns records into
//! bytes and back.
use prost::Message;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};

use super::frame::{
    ContactForce, ContactRecord, DesiredPointRecord, DynamicsFrame, GuardRecord, ReplayFrame,
    StepContacts, StepForces, StepFrame, StepInputs,
};
use super::topic;

/// A tactile contact ([`ContactRecord`]).
#[derive(Clone, PartialEq, Message)]
pub struct Contact {
    /// Index into the robot's link list.
    #[prost(uint32, tag = "1")]
    pub link: u32,
    /// Link name.
    #[prost(string, tag = "2")]
    pub link_name: String,
    /// Position in the world (m), 3 values.
    #[prost(double, repeated, tag = "3")]
    pub pos: Vec<f64>,
    /// Unit normal, 3 values.
    #[prost(double, repeated, tag = "4")]
    pub normal: Vec<f64>,
    /// Normal force (N).
    #[prost(double, tag = "5")]
    pub force: f64,
    /// Whether the link is in C∩D.
    #[prost(bool, tag = "6")]
    pub desired: bool,
}

/// A desired point of D\C ([`DesiredPointRecord`]).
#[derive(Clone, PartialEq, Message)]
pub struct DesiredPoint {
    /// Index into the robot's link list.
    #[prost(uint32, tag = "1")]
    pub link: u32,
    /// p^j (m), 3 values.
    #[prost(double, repeated, tag = "2")]
    pub pos: Vec<f64>,
    /// p_r^j (m), 3 values.
    #[prost(double, repeated, tag = "3")]
    pub reference: Vec<f64>,
    /// v^j (m/s), 3 values.
    #[prost(double, repeated, tag = "4")]
    pub velocity: Vec<f64>,
}

/// One control step ([`StepFrame`]), field for field.
#[allow(missing_docs)]
#[derive(Clone, PartialEq, Message)]
pub struct Step {
    #[prost(uint64, tag = "1")]
    pub step: u64,
    #[prost(double, tag = "2")]
    pub t: f64,
    #[prost(double, repeated, tag = "3")]
    pub q: Vec<f64>,
    #[prost(double, repeated, tag = "4")]
    pub qd: Vec<f64>,
    #[prost(double, repeated, tag = "5")]
    pub tau: Vec<f64>,
    #[prost(double, repeated, tag = "6")]
    pub tau_c: Vec<f64>,
    #[prost(double, repeated, tag = "7")]
    pub tau_d: Vec<f64>,
    #[prost(double, repeated, tag = "8")]
    pub tau_r: Vec<f64>,
    #[prost(double, repeated, tag = "9")]
    pub tau_e: Vec<f64>,
    #[prost(double, repeated, tag = "10")]
    pub tau_null: Vec<f64>,
    #[prost(double, repeated, tag = "11")]
    pub tau_limits: Vec<f64>,
    #[prost(double, repeated, tag = "12")]
    pub tau_bias: Vec<f64>,
    #[prost(message, repeated, tag = "13")]
    pub contacts: Vec<Contact>,
    #[prost(uint32, repeated, tag = "14")]
    pub c_and_d: Vec<u32>,
    #[prost(uint32, repeated, tag = "15")]
    pub c_minus_d: Vec<u32>,
    #[prost(uint32, repeated, tag = "16")]
    pub d_minus_c: Vec<u32>,
    #[prost(uint32, repeated, tag = "17")]
    pub blocking: Vec<u32>,
    #[prost(uint32, repeated, tag = "18")]
    pub k: Vec<u32>,
    #[prost(message, repeated, tag = "19")]
    pub desired_points: Vec<DesiredPoint>,
    #[prost(double, repeated, tag = "20")]
    pub ee_pos: Vec<f64>,
    #[prost(double, repeated, tag = "21")]
    pub ee_quat: Vec<f64>,
    #[prost(double, repeated, tag = "22")]
    pub ee_ref_pos: Vec<f64>,
    #[prost(double, repeated, tag = "23")]
    pub ee_ref_quat: Vec<f64>,
    #[prost(double, repeated, tag = "24")]
    pub median_normal: Vec<f64>,
    #[prost(uint32, tag = "25")]
    pub waypoint: u32,
    #[prost(string, tag = "26")]
    pub phase: String,
    #[prost(double, repeated, tag = "27")]
    pub object_pos: Vec<f64>,
    #[prost(double, repeated, tag = "28")]
    pub object_quat: Vec<f64>,
    #[prost(message, optional, tag = "29")]
    pub guard: Option<Guard>,
}

/// The safety guard's part of a step ([`GuardRecord`]).
#[derive(Clone, PartialEq, Message)]
pub struct Guard {
    /// `starting`, `running`, `holding` or `faulted`.
    #[prost(string, tag = "1")]
    pub state: String,
    /// What the guard did, and why.
    #[prost(string, repeated, tag = "2")]
    pub interventions: Vec<String>,
    /// Age of the oldest sensor data (s).
    #[prost(double, tag = "3")]
    pub sensor_age: f64,
    /// Whether the previous cycle missed its deadline.
    #[prost(bool, tag = "4")]
    pub deadline_missed: bool,
    /// The controller's torque before the guard, when it differs from `tau`.
    #[prost(double, repeated, tag = "5")]
    pub tau_controller: Vec<f64>,
}

impl From<&GuardRecord> for Guard {
    fn from(g: &GuardRecord) -> Self {
        Guard {
            state: g.state.clone(),
            interventions: g.interventions.clone(),
            sensor_age: g.sensor_age,
            deadline_missed: g.deadline_missed,
            tau_controller: g.tau_controller.clone(),
        }
    }
}

impl From<Guard> for GuardRecord {
    fn from(g: Guard) -> Self {
        GuardRecord {
            state: g.state,
            interventions: g.interventions,
            sensor_age: g.sensor_age,
            deadline_missed: g.deadline_missed,
            tau_controller: g.tau_controller,
        }
    }
}

/// A row of a matrix: one contact Jacobian row nᵀJ.
#[derive(Clone, PartialEq, Message)]
pub struct Row {
    /// The N values.
    #[prost(double, repeated, tag = "1")]
    pub values: Vec<f64>,
}

/// The dynamics of one step ([`DynamicsFrame`]).
#[allow(missing_docs)]
#[derive(Clone, PartialEq, Message)]
pub struct Dynamics {
    #[prost(uint64, tag = "1")]
    pub step: u64,
    #[prost(double, tag = "2")]
    pub t: f64,
    #[prost(uint32, tag = "3")]
    pub n: u32,
    #[prost(double, repeated, tag = "4")]
    pub mass: Vec<f64>,
    #[prost(message, repeated, tag = "5")]
    pub j_c_and_d: Vec<Row>,
    #[prost(message, repeated, tag = "6")]
    pub j_c_minus_d: Vec<Row>,
    #[prost(double, repeated, tag = "7")]
    pub tau0: Vec<f64>,
    #[prost(double, repeated, tag = "8")]
    pub n_tau0: Vec<f64>,
}

/// One replayed step ([`ReplayFrame`]).
#[allow(missing_docs)]
#[derive(Clone, PartialEq, Message)]
pub struct Replay {
    #[prost(uint64, tag = "1")]
    pub step: u64,
    #[prost(double, tag = "2")]
    pub t: f64,
    #[prost(double, repeated, tag = "3")]
    pub tau_logged: Vec<f64>,
    #[prost(double, repeated, tag = "4")]
    pub tau_replayed: Vec<f64>,
    #[prost(double, repeated, tag = "5")]
    pub tau_diff: Vec<f64>,
}

/// A wire message that is not one of the records: the field that is wrong and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProtoError {
    /// The bytes are not a protobuf message of the schema.
    #[error("not a protobuf {schema}: {detail}")]
    Wire {
        /// Schema name.
        schema: &'static str,
        /// prost's message.
        detail: String,
    },
    /// A fixed-size vector of the wrong length.
    #[error("{schema}.{field} has {len} values, expected {expected}")]
    Length {
        /// Schema name.
        schema: &'static str,
        /// Field name.
        field: &'static str,
        /// Values found.
        len: usize,
        /// Values required.
        expected: usize,
    },
}

fn fixed<const N: usize>(
    schema: &'static str,
    field: &'static str,
    v: Vec<f64>,
) -> Result<[f64; N], ProtoError> {
    let len = v.len();
    v.try_into().map_err(|_| ProtoError::Length {
        schema,
        field,
        len,
        expected: N,
    })
}

fn usizes(v: Vec<u32>) -> Vec<usize> {
    v.into_iter().map(|i| i as usize).collect()
}

fn decode<M: Message + Default>(schema: &'static str, bytes: &[u8]) -> Result<M, ProtoError> {
    M::decode(bytes).map_err(|e| ProtoError::Wire {
        schema,
        detail: e.to_string(),
    })
}

impl From<&ContactRecord> for Contact {
    fn from(c: &ContactRecord) -> Self {
        let mut m = Contact::default();
        m.assign(c);
        m
    }
}

impl Contact {
    /// Sets the message to `c`, reusing its buffers.
    fn assign(&mut self, c: &ContactRecord) {
        self.link = c.link as u32;
        self.link_name.clone_from(&c.link_name);
        put(&mut self.pos, &c.pos);
        put(&mut self.normal, &c.normal);
        self.force = c.force;
        self.desired = c.desired;
    }
}

impl Contact {
    fn into_record(self) -> Result<ContactRecord, ProtoError> {
        const S: &str = "palpate.Contact";
        Ok(ContactRecord {
            link: self.link as usize,
            link_name: self.link_name,
            pos: fixed(S, "pos", self.pos)?,
            normal: fixed(S, "normal", self.normal)?,
            force: self.force,
            desired: self.desired,
        })
    }
}

impl From<&DesiredPointRecord> for DesiredPoint {
    fn from(d: &DesiredPointRecord) -> Self {
        DesiredPoint {
            link: d.link as u32,
            pos: d.pos.to_vec(),
            reference: d.reference.to_vec(),
            velocity: d.velocity.to_vec(),
        }
    }
}

impl DesiredPoint {
    /// Sets the message to `d`, reusing its buffers.
    fn assign(&mut self, d: &DesiredPointRecord) {
        self.link = d.link as u32;
        put(&mut self.pos, &d.pos);
        put(&mut self.reference, &d.reference);
        put(&mut self.velocity, &d.velocity);
    }
}

impl DesiredPoint {
    fn into_record(self) -> Result<DesiredPointRecord, ProtoError> {
        const S: &str = "palpate.DesiredPoint";
        Ok(DesiredPointRecord {
            link: self.link as usize,
            pos: fixed(S, "pos", self.pos)?,
            reference: fixed(S, "reference", self.reference)?,
            velocity: fixed(S, "velocity", self.velocity)?,
        })
    }
}

impl From<&StepFrame> for Step {
    fn from(f: &StepFrame) -> Self {
        let mut m = Step::default();
        m.assign(f);
        m
    }
}

/// Sets `dst` to `src`, reusing its buffer.
fn put<T: Copy>(dst: &mut Vec<T>, src: &[T]) {
    dst.clear();
    dst.extend_from_slice(src);
}

/// Sets `dst` to the indices `src`, reusing its buffer.
fn put_indices(dst: &mut Vec<u32>, src: &[usize]) {
    dst.clear();
    dst.extend(src.iter().map(|&i| i as u32));
}

/// Sets the messages of `dst` to the records of `src`, reusing their buffers.
fn assign_all<M: Default, R>(dst: &mut Vec<M>, src: &[R], assign: impl Fn(&mut M, &R)) {
    dst.truncate(src.len());
    for (i, r) in src.iter().enumerate() {
        if i == dst.len() {
            dst.push(M::default());
        }
        assign(&mut dst[i], r);
    }
}

impl Step {
    /// Sets the message to the frame `f`, reusing its buffers: after a few steps of a run,
    /// without allocating.
    pub fn assign(&mut self, f: &StepFrame) {
        self.step = f.step;
        self.t = f.t;
        put(&mut self.q, &f.q);
        put(&mut self.qd, &f.qd);
        put(&mut self.tau, &f.tau);
        put(&mut self.tau_c, &f.tau_c);
        put(&mut self.tau_d, &f.tau_d);
        put(&mut self.tau_r, &f.tau_r);
        put(&mut self.tau_e, &f.tau_e);
        put(&mut self.tau_null, &f.tau_null);
        put(&mut self.tau_limits, &f.tau_limits);
        put(&mut self.tau_bias, &f.tau_bias);
        assign_all(&mut self.contacts, &f.contacts, Contact::assign);
        put_indices(&mut self.c_and_d, &f.c_and_d);
        put_indices(&mut self.c_minus_d, &f.c_minus_d);
        put_indices(&mut self.d_minus_c, &f.d_minus_c);
        put_indices(&mut self.blocking, &f.blocking);
        put_indices(&mut self.k, &f.k);
        assign_all(
            &mut self.desired_points,
            &f.desired_points,
            DesiredPoint::assign,
        );
        put(&mut self.ee_pos, &f.ee_pos);
        put(&mut self.ee_quat, &f.ee_quat);
        put(&mut self.ee_ref_pos, &f.ee_ref_pos);
        put(&mut self.ee_ref_quat, &f.ee_ref_quat);
        put(&mut self.median_normal, &f.median_normal);
        self.waypoint = f.waypoint as u32;
        self.phase.clone_from(&f.phase);
        put(&mut self.object_pos, &f.object_pos);
        put(&mut self.object_quat, &f.object_quat);
        self.guard = f.guard.as_ref().map(Guard::from);
    }
}

impl Step {
    /// The record, moving the vectors out of the message.
    pub fn into_frame(self) -> Result<StepFrame, ProtoError> {
        const S: &str = topic::STEP_SCHEMA;
        Ok(StepFrame {
            step: self.step,
            t: self.t,
            q: self.q,
            qd: self.qd,
            tau: self.tau,
            tau_c: self.tau_c,
            tau_d: self.tau_d,
            tau_r: self.tau_r,
            tau_e: self.tau_e,
            tau_null: self.tau_null,
            tau_limits: self.tau_limits,
            tau_bias: self.tau_bias,
            contacts: records(self.contacts)?,
            c_and_d: usizes(self.c_and_d),
            c_minus_d: usizes(self.c_minus_d),
            d_minus_c: usizes(self.d_minus_c),
            blocking: usizes(self.blocking),
            k: usizes(self.k),
            desired_points: self
                .desired_points
                .into_iter()
                .map(DesiredPoint::into_record)
                .collect::<Result<_, _>>()?,
            ee_pos: fixed(S, "ee_pos", self.ee_pos)?,
            ee_quat: fixed(S, "ee_quat", self.ee_quat)?,
            ee_ref_pos: fixed(S, "ee_ref_pos", self.ee_ref_pos)?,
            ee_ref_quat: fixed(S, "ee_ref_quat", self.ee_ref_quat)?,
            median_normal: fixed(S, "median_normal", self.median_normal)?,
            waypoint: self.waypoint as usize,
            phase: self.phase,
            object_pos: fixed(S, "object_pos", self.object_pos)?,
            object_quat: fixed(S, "object_quat", self.object_quat)?,
            guard: self.guard.map(GuardRecord::from),
        })
    }
}

/// Encodes a step frame into `out` (cleared first).
pub fn encode_step(frame: &StepFrame, out: &mut Vec<u8>) {
    encode_step_with(frame, &mut Step::default(), out);
}

/// [`encode_step`] through `message`, a message kept from step to step whose buffers are
/// reused (the same bytes, without allocating once they have grown).
pub fn encode_step_with(frame: &StepFrame, message: &mut Step, out: &mut Vec<u8>) {
    out.clear();
    message.assign(frame);
    message.encode_raw(out);
}

/// Decodes a step frame.
pub fn decode_step(bytes: &[u8]) -> Result<StepFrame, ProtoError> {
    decode::<Step>(topic::STEP_SCHEMA, bytes)?.into_frame()
}

/// The fields of [`Step`] that [`StepContacts`] reads; prost skips the others without
/// decoding them (a packed vector costs one length read).
#[allow(missing_docs)]
#[derive(Clone, PartialEq, Message)]
pub struct StepContactsView {
    #[prost(uint64, tag = "1")]
    pub step: u64,
    #[prost(double, tag = "2")]
    pub t: f64,
    #[prost(message, repeated, tag = "13")]
    pub contacts: Vec<Contact>,
    #[prost(string, tag = "26")]
    pub phase: String,
    #[prost(double, repeated, tag = "27")]
    pub object_pos: Vec<f64>,
    #[prost(double, repeated, tag = "28")]
    pub object_quat: Vec<f64>,
    #[prost(message, optional, tag = "29")]
    pub guard: Option<Guard>,
}

/// The fields of [`Step`] that [`StepInputs`] reads.
#[allow(missing_docs)]
#[derive(Clone, PartialEq, Message)]
pub struct StepInputsView {
    #[prost(uint64, tag = "1")]
    pub step: u64,
    #[prost(double, tag = "2")]
    pub t: f64,
    #[prost(double, repeated, tag = "3")]
    pub q: Vec<f64>,
    #[prost(double, repeated, tag = "4")]
    pub qd: Vec<f64>,
    #[prost(double, repeated, tag = "5")]
    pub tau: Vec<f64>,
    #[prost(message, repeated, tag = "13")]
    pub contacts: Vec<Contact>,
    #[prost(double, repeated, tag = "20")]
    pub ee_pos: Vec<f64>,
    #[prost(double, repeated, tag = "21")]
    pub ee_quat: Vec<f64>,
    #[prost(string, tag = "26")]
    pub phase: String,
    #[prost(double, repeated, tag = "27")]
    pub object_pos: Vec<f64>,
    #[prost(double, repeated, tag = "28")]
    pub object_quat: Vec<f64>,
    #[prost(message, optional, tag = "29")]
    pub guard: Option<Guard>,
}

fn records(contacts: Vec<Contact>) -> Result<Vec<ContactRecord>, ProtoError> {
    contacts.into_iter().map(Contact::into_record).collect()
}

/// A view of a step record ([`StepFrame`] itself, [`StepInputs`], [`StepContacts`]):
/// decoded with only its fields, from JSON (format 1) or protobuf (format 2).
pub trait StepView: serde::de::DeserializeOwned {
    /// Decodes the view from a protobuf `palpate.StepFrame`.
    fn decode_protobuf(bytes: &[u8]) -> Result<Self, ProtoError>;

    /// [`Self::decode_protobuf`] into `out`, which a view may reuse (its vectors, strings)
    /// instead of allocating. On error `out` holds a partial step.
    fn decode_protobuf_into(bytes: &[u8], out: &mut Self) -> Result<(), ProtoError> {
        *out = Self::decode_protobuf(bytes)?;
        Ok(())
    }
}

impl StepView for StepFrame {
    fn decode_protobuf(bytes: &[u8]) -> Result<Self, ProtoError> {
        decode_step(bytes)
    }
}

/// The fields of [`Step`] that [`StepForces`] reads.
#[allow(missing_docs)]
#[derive(Clone, PartialEq, Message)]
pub struct StepForcesView {
    #[prost(uint64, tag = "1")]
    pub step: u64,
    #[prost(message, repeated, tag = "13")]
    pub contacts: Vec<ContactForceView>,
    #[prost(message, optional, tag = "29")]
    pub guard: Option<Guard>,
}

/// The fields of [`Contact`] that [`ContactForce`] reads.
#[allow(missing_docs)]
#[derive(Clone, Copy, PartialEq, Message)]
pub struct ContactForceView {
    #[prost(uint32, tag = "1")]
    pub link: u32,
    #[prost(double, tag = "5")]
    pub force: f64,
    #[prost(bool, tag = "6")]
    pub desired: bool,
}

impl StepView for StepForces {
    fn decode_protobuf(bytes: &[u8]) -> Result<Self, ProtoError> {
        let v: StepForcesView = decode(topic::STEP_SCHEMA, bytes)?;
        Ok(StepForces {
            step: v.step,
            contacts: v
                .contacts
                .iter()
                .map(|c| ContactForce {
                    link: c.link as usize,
                    force: c.force,
                    desired: c.desired,
                })
                .collect(),
            guard: v.guard.map(GuardRecord::from),
        })
    }
}

impl StepView for StepContacts {
    fn decode_protobuf(bytes: &[u8]) -> Result<Self, ProtoError> {
        const S: &str = topic::STEP_SCHEMA;
        let v: StepContactsView = decode(S, bytes)?;
        Ok(StepContacts {
            step: v.step,
            t: v.t,
            contacts: records(v.contacts)?,
            phase: v.phase,
            object_pos: fixed(S, "object_pos", v.object_pos)?,
            object_quat: fixed(S, "object_quat", v.object_quat)?,
            guard: v.guard.map(GuardRecord::from),
        })
    }
}

impl StepView for StepInputs {
    fn decode_protobuf(bytes: &[u8]) -> Result<Self, ProtoError> {
        const S: &str = topic::STEP_SCHEMA;
        let v: StepInputsView = decode(S, bytes)?;
        Ok(StepInputs {
            step: v.step,
            t: v.t,
            q: v.q,
            qd: v.qd,
            tau: v.tau,
            contacts: records(v.contacts)?,
            phase: v.phase,
            object_pos: fixed(S, "object_pos", v.object_pos)?,
            object_quat: fixed(S, "object_quat", v.object_quat)?,
            ee_pos: fixed(S, "ee_pos", v.ee_pos)?,
            ee_quat: fixed(S, "ee_quat", v.ee_quat)?,
            guard: v.guard.map(GuardRecord::from),
        })
    }

    fn decode_protobuf_into(bytes: &[u8], out: &mut Self) -> Result<(), ProtoError> {
        super::proto_inputs::decode_step_inputs_into(bytes, out)
    }
}

/// Encodes a dynamics frame into `out` (cleared first).
pub fn encode_dynamics(f: &DynamicsFrame, out: &mut Vec<u8>) {
    let rows =
        |m: &[Vec<f64>]| -> Vec<Row> { m.iter().map(|r| Row { values: r.clone() }).collect() };
    out.clear();
    Dynamics {
        step: f.step,
        t: f.t,
        n: f.n as u32,
        mass: f.mass.clone(),
        j_c_and_d: rows(&f.j_c_and_d),
        j_c_minus_d: rows(&f.j_c_minus_d),
        tau0: f.tau0.clone(),
        n_tau0: f.n_tau0.clone(),
    }
    .encode_raw(out);
}

/// Decodes a dynamics frame.
pub fn decode_dynamics(bytes: &[u8]) -> Result<DynamicsFrame, ProtoError> {
    let d: Dynamics = decode(topic::DYNAMICS_SCHEMA, bytes)?;
    let rows = |m: Vec<Row>| m.into_iter().map(|r| r.values).collect();
    Ok(DynamicsFrame {
        step: d.step,
        t: d.t,
        n: d.n as usize,
        mass: d.mass,
        j_c_and_d: rows(d.j_c_and_d),
        j_c_minus_d: rows(d.j_c_minus_d),
        tau0: d.tau0,
        n_tau0: d.n_tau0,
    })
}

/// Encodes a replay frame into `out` (cleared first).
pub fn encode_replay(f: &ReplayFrame, out: &mut Vec<u8>) {
    out.clear();
    Replay {
        step: f.step,
        t: f.t,
        tau_logged: f.tau_logged.clone(),
        tau_replayed: f.tau_replayed.clone(),
        tau_diff: f.tau_diff.clone(),
    }
    .encode_raw(out);
}

/// Decodes a replay frame.
pub fn decode_replay(bytes: &[u8]) -> Result<ReplayFrame, ProtoError> {
    let r: Replay = decode(topic::REPLAY_SCHEMA, bytes)?;
    Ok(ReplayFrame {
        step: r.step,
        t: r.t,
        tau_logged: r.tau_logged,
        tau_replayed: r.tau_replayed,
        tau_diff: r.tau_diff,
    })
}

/// The kind of a field in [`MESSAGES`]: its protobuf type and whether it repeats.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    U64,
    U32,
    F64,
    Bool,
    Str,
    F64s,
    U32s,
    Strs,
    /// Repeated message, by its name in the package.
    Msgs(&'static str),
    /// Optional (single) message, by its name in the package.
    Msg(&'static str),
}

/// A field of [`MESSAGES`]: name, number, kind.
type Field = (&'static str, i32, Kind);

/// Every message of the package: name, then (field name, number, kind), in number order.
/// The descriptor is built from this table; `prost`'s attributes above must agree (tested).
const MESSAGES: &[(&str, &[Field])] = {
    use Kind::*;
    &[
        (
            "Contact",
            &[
                ("link", 1, U32),
                ("link_name", 2, Str),
                ("pos", 3, F64s),
                ("normal", 4, F64s),
                ("force", 5, F64),
                ("desired", 6, Bool),
            ],
        ),
        (
            "DesiredPoint",
            &[
                ("link", 1, U32),
                ("pos", 2, F64s),
                ("reference", 3, F64s),
                ("velocity", 4, F64s),
            ],
        ),
        (
            "StepFrame",
            &[
                ("step", 1, U64),
                ("t", 2, F64),
                ("q", 3, F64s),
                ("qd", 4, F64s),
                ("tau", 5, F64s),
                ("tau_c", 6, F64s),
                ("tau_d", 7, F64s),
                ("tau_r", 8, F64s),
                ("tau_e", 9, F64s),
                ("tau_null", 10, F64s),
                ("tau_limits", 11, F64s),
                ("tau_bias", 12, F64s),
                ("contacts", 13, Msgs("Contact")),
                ("c_and_d", 14, U32s),
                ("c_minus_d", 15, U32s),
                ("d_minus_c", 16, U32s),
                ("blocking", 17, U32s),
                ("k", 18, U32s),
                ("desired_points", 19, Msgs("DesiredPoint")),
                ("ee_pos", 20, F64s),
                ("ee_quat", 21, F64s),
                ("ee_ref_pos", 22, F64s),
                ("ee_ref_quat", 23, F64s),
                ("median_normal", 24, F64s),
                ("waypoint", 25, U32),
                ("phase", 26, Str),
                ("object_pos", 27, F64s),
                ("object_quat", 28, F64s),
                ("guard", 29, Msg("Guard")),
            ],
        ),
        (
            "Guard",
            &[
                ("state", 1, Str),
                ("interventions", 2, Strs),
                ("sensor_age", 3, F64),
                ("deadline_missed", 4, Bool),
                ("tau_controller", 5, F64s),
            ],
        ),
        ("Row", &[("values", 1, F64s)]),
        (
            "DynamicsFrame",
            &[
                ("step", 1, U64),
                ("t", 2, F64),
                ("n", 3, U32),
                ("mass", 4, F64s),
                ("j_c_and_d", 5, Msgs("Row")),
                ("j_c_minus_d", 6, Msgs("Row")),
                ("tau0", 7, F64s),
                ("n_tau0", 8, F64s),
            ],
        ),
        (
            "ReplayFrame",
            &[
                ("step", 1, U64),
                ("t", 2, F64),
                ("tau_logged", 3, F64s),
                ("tau_replayed", 4, F64s),
                ("tau_diff", 5, F64s),
            ],
        ),
    ]
};

/// Package of the messages (schema names are `palpate.<Message>`).
pub const PACKAGE: &str = "palpate";

fn field(name: &str, number: i32, kind: Kind) -> FieldDescriptorProto {
    let (ty, label, type_name) = match kind {
        Kind::U64 => (Type::Uint64, Label::Optional, None),
        Kind::U32 => (Type::Uint32, Label::Optional, None),
        Kind::F64 => (Type::Double, Label::Optional, None),
        Kind::Bool => (Type::Bool, Label::Optional, None),
        Kind::Str => (Type::String, Label::Optional, None),
        Kind::F64s => (Type::Double, Label::Repeated, None),
        Kind::U32s => (Type::Uint32, Label::Repeated, None),
        Kind::Strs => (Type::String, Label::Repeated, None),
        Kind::Msgs(m) => (
            Type::Message,
            Label::Repeated,
            Some(format!(".{PACKAGE}.{m}")),
        ),
        Kind::Msg(m) => (
            Type::Message,
            Label::Optional,
            Some(format!(".{PACKAGE}.{m}")),
        ),
    };
    FieldDescriptorProto {
        name: Some(name.to_string()),
        number: Some(number),
        label: Some(label as i32),
        r#type: Some(ty as i32),
        type_name,
        json_name: Some(name.to_string()),
        ..Default::default()
    }
}

/// The `FileDescriptorSet` of the package (one file, `palpate/log.proto`, proto3), encoded:
/// the schema data of every protobuf channel of palpate (the schema name picks the message).
pub fn descriptor_set() -> Vec<u8> {
    let file = FileDescriptorProto {
        name: Some("palpate/log.proto".to_string()),
        package: Some(PACKAGE.to_string()),
        syntax: Some("proto3".to_string()),
        message_type: MESSAGES
            .iter()
            .map(|(name, fields)| DescriptorProto {
                name: Some(name.to_string()),
                field: fields.iter().map(|&(n, num, k)| field(n, num, k)).collect(),
                ..Default::default()
            })
            .collect(),
        ..Default::default()
    };
    FileDescriptorSet { file: vec![file] }.encode_to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;
    use prost::encoding::{decode_key, decode_varint, WireType};

    /// Every (field number, wire type) at the top level of an encoded message.
    fn wire_fields(mut bytes: &[u8]) -> Vec<(u32, WireType)> {
        let mut out = Vec::new();
        while !bytes.is_empty() {
            let (tag, wire) = decode_key(&mut bytes).unwrap();
            out.push((tag, wire));
            let skip = match wire {
                WireType::Varint => {
                    decode_varint(&mut bytes).unwrap();
                    0
                }
                WireType::SixtyFourBit => 8,
                WireType::ThirtyTwoBit => 4,
                WireType::LengthDelimited => decode_varint(&mut bytes).unwrap() as usize,
                w => panic!("unexpected wire type {w:?}"),
            };
            bytes = &bytes[skip..];
        }
        out
    }

    fn expected_wire(kind: Kind) -> WireType {
        match kind {
            Kind::U64 | Kind::U32 | Kind::Bool => WireType::Varint,
            Kind::F64 => WireType::SixtyFourBit,
            // proto3 packs repeated scalars.
            Kind::Str | Kind::Strs | Kind::F64s | Kind::U32s | Kind::Msgs(_) | Kind::Msg(_) => {
                WireType::LengthDelimited
            }
        }
    }

    fn table(name: &str) -> Vec<(u32, WireType)> {
        let (_, fields) = MESSAGES.iter().find(|(n, _)| *n == name).unwrap();
        fields
            .iter()
            .map(|&(_, num, k)| (num as u32, expected_wire(k)))
            .collect()
    }

    fn full_frame() -> StepFrame {
        let v = |x: f64| vec![x, -x, f64::NAN];
        StepFrame {
            step: 7,
            t: 0.007,
            q: v(1.0),
            qd: v(2.0),
            tau: v(3.0),
            tau_c: v(4.0),
            tau_d: v(5.0),
            tau_r: v(6.0),
            tau_e: v(7.0),
            tau_null: v(8.0),
            tau_limits: v(9.0),
            tau_bias: v(10.0),
            contacts: vec![ContactRecord {
                link: 3,
                link_name: "index_link_3".into(),
                pos: [0.1, 0.2, 0.3],
                normal: [0.0, 0.0, 1.0],
                force: 0.5,
                desired: true,
            }],
            c_and_d: vec![3],
            c_minus_d: vec![4],
            d_minus_c: vec![5],
            blocking: vec![4],
            k: vec![1, 2],
            desired_points: vec![DesiredPointRecord {
                link: 5,
                pos: [1.0, 2.0, 3.0],
                reference: [4.0, 5.0, 6.0],
                velocity: [7.0, 8.0, f64::INFINITY],
            }],
            ee_pos: [1.0, 2.0, 3.0],
            ee_quat: [1.0, 0.0, 0.0, 0.0],
            ee_ref_pos: [4.0, 5.0, 6.0],
            ee_ref_quat: [0.0, 1.0, 0.0, 0.0],
            median_normal: [0.0, 0.0, -1.0],
            waypoint: 2,
            phase: "explore".into(),
            object_pos: [0.5, 0.5, 0.5],
            object_quat: [0.0, 0.0, 0.0, 1.0],
            guard: Some(GuardRecord {
                state: "holding".into(),
                // One name: repeated strings are not packed (one record per entry).
                interventions: vec!["stale_sensor".into()],
                sensor_age: 0.012,
                deadline_missed: true,
                tau_controller: vec![11.0, -11.0],
            }),
        }
    }

    #[test]
    fn the_descriptor_table_matches_the_prost_messages() {
        let frame = full_frame();
        let mut bytes = Vec::new();
        encode_step(&frame, &mut bytes);
        assert_eq!(wire_fields(&bytes), table("StepFrame"));
        let c = Contact::from(&frame.contacts[0]).encode_to_vec();
        assert_eq!(wire_fields(&c), table("Contact"));
        let d = DesiredPoint::from(&frame.desired_points[0]).encode_to_vec();
        assert_eq!(wire_fields(&d), table("DesiredPoint"));
        let g = Guard::from(frame.guard.as_ref().unwrap()).encode_to_vec();
        assert_eq!(wire_fields(&g), table("Guard"));
        let dynamics = DynamicsFrame {
            step: 1,
            t: 0.001,
            n: 2,
            mass: vec![1.0, 0.0, 0.0, 1.0],
            j_c_and_d: vec![vec![1.0, 2.0]],
            j_c_minus_d: vec![vec![3.0, 4.0]],
            tau0: vec![0.5, 0.5],
            n_tau0: vec![0.25, 0.25],
        };
        encode_dynamics(&dynamics, &mut bytes);
        assert_eq!(wire_fields(&bytes), table("DynamicsFrame"));
        assert_eq!(decode_dynamics(&bytes).unwrap(), dynamics);
        let replay = ReplayFrame {
            step: 1,
            t: 0.001,
            tau_logged: vec![1.0],
            tau_replayed: vec![2.0],
            tau_diff: vec![1.0],
        };
        encode_replay(&replay, &mut bytes);
        assert_eq!(wire_fields(&bytes), table("ReplayFrame"));
        assert_eq!(decode_replay(&bytes).unwrap(), replay);
    }

    #[test]
    fn a_step_round_trips_bit_for_bit_non_finite_values_included() {
        let frame = full_frame();
        let mut bytes = Vec::new();
        encode_step(&frame, &mut bytes);
        let back = decode_step(&bytes).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back.q), bits(&frame.q));
        assert_eq!(
            back.desired_points[0].velocity[2].to_bits(),
            f64::INFINITY.to_bits()
        );
        // NaN != NaN: compare the rest with the NaNs replaced.
        let mut a = back.clone();
        let mut b = frame.clone();
        for f in [&mut a, &mut b] {
            for v in [
                &mut f.q,
                &mut f.qd,
                &mut f.tau,
                &mut f.tau_c,
                &mut f.tau_d,
                &mut f.tau_r,
                &mut f.tau_e,
                &mut f.tau_null,
                &mut f.tau_limits,
                &mut f.tau_bias,
            ] {
                v.pop();
            }
        }
        assert_eq!(a, b);
    }

    #[test]
    fn the_views_decode_their_fields_of_a_whole_step() {
        let frame = full_frame();
        let mut bytes = Vec::new();
        encode_step(&frame, &mut bytes);
        let c = StepContacts::decode_protobuf(&bytes).unwrap();
        assert_eq!(
            (
                c.step,
                c.t,
                &c.contacts,
                &c.phase,
                c.object_pos,
                c.object_quat
            ),
            (
                frame.step,
                frame.t,
                &frame.contacts,
                &frame.phase,
                frame.object_pos,
                frame.object_quat
            )
        );
        let i = StepInputs::decode_protobuf(&bytes).unwrap();
        assert_eq!(i.tau[..2], frame.tau[..2]);
        assert_eq!(i.q.len(), 3);
        assert_eq!((i.ee_pos, i.ee_quat), (frame.ee_pos, frame.ee_quat));
        assert_eq!(i.contacts, frame.contacts);
    }

    #[test]
    fn a_wrong_length_names_the_field() {
        let mut step = Step::from(&full_frame());
        step.ee_quat.pop();
        let e = decode_step(&step.encode_to_vec()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "palpate.StepFrame.ee_quat has 3 values, expected 4"
        );
        assert!(matches!(
            decode_step(&[0xff, 0xff]),
            Err(ProtoError::Wire { .. })
        ));
    }

    #[test]
    fn the_descriptor_names_every_schema_of_the_package() {
        let set = FileDescriptorSet::decode(descriptor_set().as_slice()).unwrap();
        let names: Vec<String> = set.file[0]
            .message_type
            .iter()
            .map(|m| format!("{PACKAGE}.{}", m.name()))
            .collect();
        for schema in [
            topic::STEP_SCHEMA,
            topic::DYNAMICS_SCHEMA,
            topic::REPLAY_SCHEMA,
        ] {
            assert!(names.iter().any(|n| n == schema), "{schema} in {names:?}");
        }
    }
}
