//! Decoding a protobuf step into a [`StepInputs`] that is reused from step to step, with no
//! heap allocation once its vectors and strings have grown to the run's sizes: what an
//! open-loop replay reads on every step ([`super::LogReader::next_step_into`]).
//!
//! The derived decoding ([`super::proto::StepInputsView`], then a conversion) builds a new
//! vector for every repeated field and three heap objects for every contact, about thirty
//! allocations a step. Here the fields are merged straight into the reused record with
//! `prost`'s own field codecs (`prost::encoding`, the functions its derived code calls), and
//! the fixed-size fields (positions, quaternions) are counted into their arrays instead of
//! collected. The result, and which input is an error, are those of the derived decoding;
//! a test checks both against each other on real, truncated and altered messages.
use prost::bytes::Buf;
use prost::encoding::{
    bool as pbool, decode_key, double, merge_loop, message, skip_field, string, uint32, uint64,
    DecodeContext, WireType,
};
use prost::DecodeError;

use super::frame::{ContactRecord, GuardRecord, StepInputs};
use super::proto::{Guard, ProtoError};
use super::topic;

/// Values merged into a fixed-size array so far: the array holds the first `N`, and the
/// count says whether there were exactly `N`.
#[derive(Default)]
struct Count(usize);

/// Merges one occurrence of a `repeated double` field (packed or not) into `arr`.
fn merge_fixed<const N: usize>(
    wire_type: WireType,
    arr: &mut [f64; N],
    count: &mut Count,
    buf: &mut &[u8],
    ctx: DecodeContext,
) -> Result<(), DecodeError> {
    let mut one = |buf: &mut &[u8], wire_type: WireType, ctx: DecodeContext| {
        let mut v = 0.0;
        double::merge(wire_type, &mut v, buf, ctx)?;
        if count.0 < N {
            arr[count.0] = v;
        }
        count.0 += 1;
        Ok(())
    };
    if wire_type == WireType::LengthDelimited {
        // Packed, as `prost` merges it: 8-byte values up to the declared length.
        merge_loop(&mut (), buf, ctx, |_, buf, ctx| {
            one(buf, WireType::SixtyFourBit, ctx)
        })
    } else {
        one(buf, wire_type, ctx)
    }
}

/// The length check of a fixed-size field, as the derived decoding makes it.
fn check_len<const N: usize>(
    schema: &'static str,
    field: &'static str,
    count: &Count,
) -> Result<(), ProtoError> {
    if count.0 == N {
        Ok(())
    } else {
        Err(ProtoError::Length {
            schema,
            field,
            len: count.0,
            expected: N,
        })
    }
}

/// Merges one `palpate.Contact` into `c` (reset first); the first length error among its
/// fixed-size fields goes to `length_error` unless one is there already.
fn merge_contact(
    c: &mut ContactRecord,
    buf: &mut &[u8],
    ctx: DecodeContext,
    length_error: &mut Option<ProtoError>,
) -> Result<(), DecodeError> {
    const S: &str = "palpate.Contact";
    c.link = 0;
    c.link_name.clear();
    c.force = 0.0;
    c.desired = false;
    let (mut pos, mut normal) = (Count::default(), Count::default());
    let mut link = 0u32;
    merge_loop(c, buf, ctx, |c, buf, ctx| {
        let (tag, wire_type) = decode_key(buf)?;
        match tag {
            1 => uint32::merge(wire_type, &mut link, buf, ctx),
            2 => string::merge(wire_type, &mut c.link_name, buf, ctx),
            3 => merge_fixed(wire_type, &mut c.pos, &mut pos, buf, ctx),
            4 => merge_fixed(wire_type, &mut c.normal, &mut normal, buf, ctx),
            5 => double::merge(wire_type, &mut c.force, buf, ctx),
            6 => pbool::merge(wire_type, &mut c.desired, buf, ctx),
            _ => skip_field(wire_type, tag, buf, ctx),
        }
    })?;
    c.link = link as usize;
    if length_error.is_none() {
        *length_error = check_len::<3>(S, "pos", &pos)
            .and_then(|_| check_len::<3>(S, "normal", &normal))
            .err();
    }
    Ok(())
}

/// Decodes a protobuf `palpate.StepFrame` into `out`, reusing its vectors and strings:
/// the same record, and the same errors, as [`super::proto::StepView::decode_protobuf`]
/// for [`StepInputs`]. On error `out` holds a partial step.
pub fn decode_step_inputs_into(bytes: &[u8], out: &mut StepInputs) -> Result<(), ProtoError> {
    const S: &str = topic::STEP_SCHEMA;
    let wire = |e: DecodeError| ProtoError::Wire {
        schema: S,
        detail: e.to_string(),
    };
    out.step = 0;
    out.t = 0.0;
    out.q.clear();
    out.qd.clear();
    out.tau.clear();
    out.phase.clear();
    let mut contacts = 0usize;
    let mut contact_error = None;
    let [mut object_pos, mut object_quat, mut ee_pos, mut ee_quat] =
        std::array::from_fn(|_| Count::default());
    let mut guard: Option<Guard> = None;
    let mut buf = bytes;
    let ctx = DecodeContext::default();
    while buf.has_remaining() {
        let (tag, wire_type) = decode_key(&mut buf).map_err(wire)?;
        let ctx = ctx.clone();
        let b = &mut buf;
        match tag {
            1 => uint64::merge(wire_type, &mut out.step, b, ctx),
            2 => double::merge(wire_type, &mut out.t, b, ctx),
            3 => double::merge_repeated(wire_type, &mut out.q, b, ctx),
            4 => double::merge_repeated(wire_type, &mut out.qd, b, ctx),
            5 => double::merge_repeated(wire_type, &mut out.tau, b, ctx),
            13 => {
                if wire_type != WireType::LengthDelimited {
                    // The derived decoding's own wire-type error.
                    prost::encoding::check_wire_type(WireType::LengthDelimited, wire_type)
                } else {
                    if contacts == out.contacts.len() {
                        out.contacts.push(ContactRecord::default());
                    }
                    contacts += 1;
                    merge_contact(&mut out.contacts[contacts - 1], b, ctx, &mut contact_error)
                }
            }
            20 => merge_fixed(wire_type, &mut out.ee_pos, &mut ee_pos, b, ctx),
            21 => merge_fixed(wire_type, &mut out.ee_quat, &mut ee_quat, b, ctx),
            26 => string::merge(wire_type, &mut out.phase, b, ctx),
            27 => merge_fixed(wire_type, &mut out.object_pos, &mut object_pos, b, ctx),
            28 => merge_fixed(wire_type, &mut out.object_quat, &mut object_quat, b, ctx),
            29 => message::merge(wire_type, guard.get_or_insert_with(Guard::default), b, ctx),
            _ => skip_field(wire_type, tag, b, ctx),
        }
        .map_err(wire)?;
    }
    out.contacts.truncate(contacts);
    if let Some(e) = contact_error {
        return Err(e);
    }
    check_len::<3>(S, "object_pos", &object_pos)?;
    check_len::<4>(S, "object_quat", &object_quat)?;
    check_len::<3>(S, "ee_pos", &ee_pos)?;
    check_len::<4>(S, "ee_quat", &ee_quat)?;
    out.guard = guard.map(GuardRecord::from);
    Ok(())
}
