//! Contact-status hysteresis (`control.contact_hold_steps`): the controller keeps a link in
//! C for a few steps after the skin last sensed it, with the last contact it sensed there.
//!
//! The authors' code keeps every contact `CONTACT_COUNTER_RESET` = 20 cycles after its last
//! detection, so a contact whose force flickers around the sensing threshold keeps its
//! contact task instead of dropping to D\C and restarting its desired point. The held
//! contacts exist only inside the controller: what is logged and counted is what the skin
//! senses.
use super::Contact;

/// A contact the controller still holds, and for how many more steps.
#[derive(Debug, Clone, PartialEq)]
pub struct HeldContact {
    /// The last sensed contact of its link.
    pub contact: Contact,
    /// Steps left before the link leaves C.
    pub steps_left: u32,
}

/// The contacts the controller uses this step: every sensed contact (which restarts its
/// link's count at `hold_steps`), plus, for the `hold_steps` steps after a link was last
/// sensed, the last contact sensed there. `sensed` is sorted by link; so are `held` and the
/// result. With `hold_steps` = 0 the result is `sensed`.
pub fn hold_contacts(
    held: &mut Vec<HeldContact>,
    sensed: &[Contact],
    hold_steps: u32,
) -> Vec<Contact> {
    held.retain_mut(|h| {
        if sensed.iter().any(|c| c.link == h.contact.link) {
            return false;
        }
        if h.steps_left == 0 {
            return false;
        }
        h.steps_left -= 1;
        true
    });
    let mut out: Vec<Contact> = sensed.to_vec();
    out.extend(held.iter().map(|h| h.contact.clone()));
    out.sort_by_key(|c| c.link);
    if hold_steps > 0 {
        held.extend(sensed.iter().map(|c| HeldContact {
            contact: c.clone(),
            steps_left: hold_steps,
        }));
        held.sort_by_key(|h| h.contact.link);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, Vector3};

    fn contact(link: usize) -> Contact {
        Contact {
            link,
            pos: Vector3::new(link as f64, 0.0, 0.0),
            normal: Vector3::z(),
            force: 0.5,
            jac: DMatrix::zeros(3, 1),
        }
    }

    fn links(c: &[Contact]) -> Vec<usize> {
        c.iter().map(|c| c.link).collect()
    }

    #[test]
    fn a_lost_contact_is_held_for_the_set_number_of_steps_then_dropped() {
        let mut held = Vec::new();
        let both = hold_contacts(&mut held, &[contact(2), contact(5)], 3);
        assert_eq!(links(&both), [2, 5]);
        // Link 5 is lost: held, with its last contact, for the 3 steps after it was sensed.
        for _ in 0..3 {
            let now = hold_contacts(&mut held, &[contact(2)], 3);
            assert_eq!(links(&now), [2, 5]);
            assert_eq!(now[1], contact(5));
        }
        assert_eq!(links(&hold_contacts(&mut held, &[contact(2)], 3)), [2]);
        // Sensed again: its count restarts; link 2, now lost, is held in turn.
        assert_eq!(links(&hold_contacts(&mut held, &[contact(5)], 3)), [2, 5]);
        assert_eq!(links(&hold_contacts(&mut held, &[], 3)), [2, 5]);
        // Without hysteresis only the sensed contacts are used.
        let mut none = Vec::new();
        hold_contacts(&mut none, &[contact(1)], 0);
        assert!(hold_contacts(&mut none, &[], 0).is_empty());
        assert!(none.is_empty());
    }
}
