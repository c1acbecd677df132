//! Contact-status hysteresis (`control.contact_hold_steps`): the controller keeps a link in
//! C for a few steps after the skin last sensed it, with the last contact it sensed there.
//!
//! The authors' code keeps every contact `CONTACT_COUNTER_RESET` = 20 cycles after its last
//! detection, so a contact whose force flickers around the sensing threshold keeps its
//! contact task instead of dropping to D\C and restarting its desired point. The held
//! contacts exist only inside the controller: what is logged and counted is what the skin
//! senses.
use super::contact_buffer::{assign_contact, ContactBuffer};
use super::linalg::reserve_to;
use super::Contact;

/// The contacts the controller holds, sorted by link, each with the steps left before its
/// link leaves C. With hysteresis on, they are after [`HeldContacts::update`] exactly the
/// contacts the controller uses: the sensed ones (their count restarted) and the lost ones
/// still held. The storage is reused, so an update allocates only for a link not held
/// before.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HeldContacts {
    /// The last sensed contact of every held link.
    contacts: ContactBuffer,
    /// Steps left, by contact.
    steps_left: Vec<u32>,
}

impl HeldContacts {
    /// Makes room for `links` contacts with 3×`dof` Jacobians.
    pub fn reserve(&mut self, links: usize, dof: usize) {
        self.contacts.reserve(links, dof);
        reserve_to(&mut self.steps_left, links);
    }

    /// The held contacts.
    pub fn contacts(&self) -> &[Contact] {
        self.contacts.as_slice()
    }

    /// Steps left before each held contact's link leaves C.
    pub fn steps_left(&self) -> &[u32] {
        &self.steps_left
    }

    /// Whether no contact is held.
    pub fn is_empty(&self) -> bool {
        self.contacts.is_empty()
    }

    /// One step: the contacts the controller uses, given the `sensed` ones (sorted by
    /// link). Every sensed contact restarts its link's count at `hold_steps`; for the
    /// `hold_steps` steps after a link was last sensed, the last contact sensed there is
    /// used too. With `hold_steps` = 0 the result is `sensed` (merged, in `merged`, with
    /// whatever was held before). The result is sorted by link.
    pub fn update<'a>(
        &'a mut self,
        sensed: &'a [Contact],
        hold_steps: u32,
        merged: &'a mut ContactBuffer,
    ) -> &'a [Contact] {
        // Links sensed now are refreshed below (or, without hysteresis, dropped); the others
        // age and expire. The kept ones stay in order.
        let mut kept = 0;
        // Both lists are sorted by link: one pass over the sensed ones.
        let mut next_sensed = 0;
        for r in 0..self.contacts.len() {
            let link = self.contacts.as_slice()[r].link;
            while sensed.get(next_sensed).is_some_and(|c| c.link < link) {
                next_sensed += 1;
            }
            let keep = if sensed.get(next_sensed).is_some_and(|c| c.link == link) {
                hold_steps > 0
            } else if self.steps_left[r] == 0 {
                false
            } else {
                self.steps_left[r] -= 1;
                true
            };
            if keep {
                self.contacts.as_mut_slice().swap(kept, r);
                self.steps_left.swap(kept, r);
                kept += 1;
            }
        }
        self.contacts.truncate(kept);
        self.steps_left.truncate(kept);
        if hold_steps == 0 {
            // Both lists are sorted by link and disjoint: merge them.
            merged.clear();
            let mut rest = self.contacts().iter().peekable();
            for c in sensed {
                while let Some(h) = rest.next_if(|h| h.link < c.link) {
                    merged.push(h);
                }
                merged.push(c);
            }
            rest.for_each(|h| merged.push(h));
            return merged.as_slice();
        }
        for c in sensed {
            match self.contacts().binary_search_by_key(&c.link, |h| h.link) {
                Ok(i) => {
                    assign_contact(&mut self.contacts.as_mut_slice()[i], c);
                    self.steps_left[i] = hold_steps;
                }
                Err(i) => {
                    self.contacts.insert(i, c);
                    self.steps_left.insert(i, hold_steps);
                }
            }
        }
        self.contacts()
    }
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

    fn links(held: &mut HeldContacts, sensed: &[Contact], hold: u32) -> Vec<usize> {
        let mut merged = ContactBuffer::default();
        let now = held.update(sensed, hold, &mut merged);
        now.iter().map(|c| c.link).collect()
    }

    #[test]
    fn a_lost_contact_is_held_for_the_set_number_of_steps_then_dropped() {
        let mut held = HeldContacts::default();
        assert_eq!(links(&mut held, &[contact(2), contact(5)], 3), [2, 5]);
        // Link 5 is lost: held, with its last contact, for the 3 steps after it was sensed.
        for _ in 0..3 {
            assert_eq!(links(&mut held, &[contact(2)], 3), [2, 5]);
            assert_eq!(held.contacts()[1], contact(5));
        }
        assert_eq!(links(&mut held, &[contact(2)], 3), [2]);
        // Sensed again: its count restarts; link 2, now lost, is held in turn.
        assert_eq!(links(&mut held, &[contact(5)], 3), [2, 5]);
        assert_eq!(held.steps_left(), [2, 3]);
        assert_eq!(links(&mut held, &[], 3), [2, 5]);
        // A new link between held ones keeps the order.
        assert_eq!(links(&mut held, &[contact(3)], 3), [2, 3, 5]);
        // Without hysteresis only the sensed contacts are used.
        let mut none = HeldContacts::default();
        assert_eq!(links(&mut none, &[contact(1)], 0), [1]);
        assert!(links(&mut none, &[], 0).is_empty());
        assert!(none.is_empty());
    }
}
