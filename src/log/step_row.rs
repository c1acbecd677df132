//! [`StepRow`]: the statistics of one control step, computed from its frame alone (contact
//! counts, desired and undesired, and the largest and mean forces).
//!
//! It lives in the log because the writer puts one on [`super::topic::STATS`] per step;
//! [`crate::metrics::StepTable`] stores the same rows in columns (its module documents each
//! column, and why steps without contact have `None` forces rather than 0 or NaN).
use super::frame::{ContactRecord, StepContacts, StepFrame};

/// The per-step statistics of one step: the message of the log's [`super::topic::STATS`]
/// channel, and one row of a [`StepTable`](crate::metrics::StepTable) (see there for the
/// meaning of each column).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StepRow {
    /// Step index.
    pub step: u64,
    /// Time (s).
    pub t: f64,
    /// Phase name.
    pub phase: String,
    /// Contacts.
    pub contacts: u32,
    /// Desired contacts (C∩D).
    pub desired_contacts: u32,
    /// Undesired contacts (C\D).
    pub undesired_contacts: u32,
    /// Largest contact force (N), `None` without contact.
    pub max_force: Option<f64>,
    /// Mean contact force (N), `None` without contact.
    pub avg_force: Option<f64>,
    /// Largest undesired contact force (N), `None` without undesired contact.
    pub undesired_force_max: Option<f64>,
}

impl StepRow {
    /// The row of one frame.
    pub fn of(f: &StepFrame) -> StepRow {
        Self::of_parts(f.step, f.t, &f.phase, &f.contacts)
    }

    /// The row of a step decoded without its joint-space vectors.
    pub fn of_contacts(f: &StepContacts) -> StepRow {
        Self::of_parts(f.step, f.t, &f.phase, &f.contacts)
    }

    fn of_parts(step: u64, t: f64, phase: &str, contacts: &[ContactRecord]) -> StepRow {
        let (max_force, avg_force) = match max_and_mean_force(contacts) {
            Some((max, avg)) => (Some(max), Some(avg)),
            None => (None, None),
        };
        let undesired = || contacts.iter().filter(|c| !c.desired);
        let undesired_contacts = count(undesired().count());
        let undesired_force_max = if undesired_contacts == 0 {
            None
        } else {
            Some(
                undesired()
                    .map(|c: &ContactRecord| c.force)
                    .fold(f64::MIN, f64::max),
            )
        };
        let n = count(contacts.len());
        StepRow {
            step,
            t,
            phase: phase.to_string(),
            contacts: n,
            desired_contacts: n - undesired_contacts,
            undesired_contacts,
            max_force,
            avg_force,
            undesired_force_max,
        }
    }
}

/// The largest and the mean force of a step's contacts; `None` without contact.
pub fn max_and_mean_force(contacts: &[ContactRecord]) -> Option<(f64, f64)> {
    max_and_mean(contacts.iter().map(|c| c.force))
}

/// [`max_and_mean_force`] of the forces themselves.
pub fn max_and_mean(forces: impl Iterator<Item = f64> + Clone) -> Option<(f64, f64)> {
    let n = forces.clone().count();
    if n == 0 {
        return None;
    }
    let max = forces.clone().fold(f64::MIN, f64::max);
    let avg = forces.sum::<f64>() / n as f64;
    Some((max, avg))
}

fn count(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}
