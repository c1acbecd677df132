//! The controller's scratch memory: every buffer a step needs, sized by the first steps and
//! reused afterwards, so that [`super::Controller::step_into`] allocates nothing once the
//! robot has been seen with its usual numbers of contacts.
use nalgebra::DVector;

use super::linalg::reserve_to;

use super::contact_buffer::ContactBuffer;
use super::nullspace::{HeldJointWorkspace, Inertia, ProjectionWorkspace, Projector};
use super::tree::TreePattern;
use super::Structure;

/// Buffers of one controller, kept between steps. Their contents carry no state: every
/// step overwrites what it reads.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    /// The factorised inertia of the step.
    pub inertia: Inertia,
    /// The controller's contacts when they are neither the input's nor the held ones.
    pub contacts: ContactBuffer,
    /// Links of the controller's contacts.
    pub contact_links: Vec<usize>,
    /// The set D, sorted and without duplicates.
    pub desired: Vec<usize>,
    /// Algorithm 1.
    pub projection: ProjectionWorkspace,
    /// The joint-limit level's buffers.
    pub held: HeldJointWorkspace,
    /// The top-priority joint-limit task's projector ([`super::LimitLevel::TopPriority`]).
    pub limits: Projector,
    /// Joints whose limit task is active (the held joints).
    pub limit_rows: Vec<usize>,
    /// Their limit torques f (the PD away from the limit).
    pub limit_torques: Vec<f64>,
    /// τ_d + τ_r + τ_e, kept while the limit level adds to τ_0.
    pub tau0_plain: Vec<f64>,
    /// The sensed contacts sorted by link, when the input's were not.
    pub sorted_contacts: ContactBuffer,
    /// τ_c + N_τ0 τ_0.
    pub tau_contact: Vec<f64>,
    /// M⁻¹ (τ_c + N_τ0 τ_0).
    pub acc: Vec<f64>,
    /// Contact Jacobian rows no output currently holds, for reuse.
    pub spare_rows: Vec<DVector<f64>>,
}

impl Workspace {
    /// A workspace with room for the robot of `structure` (at most one contact per link):
    /// the steps then allocate nothing. Its inertia uses the tree pattern of the
    /// structure's chains when they form one.
    pub fn new(structure: &Structure) -> Self {
        let (dof, links) = (structure.dof, structure.links());
        let mut ws = Self::default();
        if let Some(pattern) = TreePattern::from_chains(dof, &structure.chains) {
            ws.inertia = Inertia::for_tree(pattern);
        }
        ws.inertia.reserve(dof);
        ws.contacts.reserve(links, dof);
        ws.sorted_contacts.reserve(links, dof);
        reserve_to(&mut ws.contact_links, links);
        reserve_to(&mut ws.desired, links);
        ws.projection.reserve(dof, links);
        ws.held.reserve(dof, links);
        ws.limits.reserve(dof, dof);
        reserve_to(&mut ws.limit_rows, dof);
        reserve_to(&mut ws.limit_torques, dof);
        reserve_to(&mut ws.tau0_plain, dof);
        reserve_to(&mut ws.tau_contact, dof);
        reserve_to(&mut ws.acc, dof);
        ws.spare_rows = vec![DVector::zeros(dof); links];
        ws
    }
}

/// Sets `rows` to `len` vectors of `dof` entries, moving vectors between it and `spare` so
/// that their buffers are reused.
pub fn resize_rows(
    rows: &mut Vec<DVector<f64>>,
    len: usize,
    dof: usize,
    spare: &mut Vec<DVector<f64>>,
) {
    while rows.len() > len {
        spare.extend(rows.pop());
    }
    while rows.len() < len {
        rows.push(spare.pop().unwrap_or_else(|| DVector::zeros(dof)));
    }
    for r in rows.iter_mut() {
        sized(r, dof);
    }
}

/// Gives `v` `n` entries (reallocating only when its length differs); the entries are for
/// the caller to overwrite.
pub fn sized(v: &mut DVector<f64>, n: usize) {
    if v.len() != n {
        *v = DVector::zeros(n);
    }
}

/// `n` zeros in `v`, reusing its buffer.
pub fn zeroed(v: &mut DVector<f64>, n: usize) {
    sized(v, n);
    v.as_mut_slice().fill(0.0);
}
