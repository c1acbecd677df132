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
        let held = self.contacts.as_mut_slice();
        for r in 0..held.len() {
            let link = held[r].link;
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
                // Nothing to move while no contact was dropped before this one.
                if kept != r {
                    held.swap(kept, r);
                    self.steps_left.swap(kept, r);
                }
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
        // The held links are sorted too: a second merged pass finds each sensed link's place
        // (where it is held, or where it goes in), as a binary search would.
        let mut at = 0;
        for c in sensed {
            let held = self.contacts.as_slice();
            while held.get(at).is_some_and(|h| h.link < c.link) {
                at += 1;
            }
            if held.get(at).is_some_and(|h| h.link == c.link) {
                assign_contact(&mut self.contacts.as_mut_slice()[at], c);
                self.steps_left[at] = hold_steps;
            } else {
                self.contacts.insert(at, c);
                self.steps_left.insert(at, hold_steps);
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

    /// Random sensed sets against the definition: a link is used while at most
    /// `hold` steps have passed since it was last sensed, with its last sensed contact.
    #[test]
    fn random_sequences_hold_every_link_as_defined() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let (links, hold) = (12, 3);
        let mut held = HeldContacts::default();
        let mut merged = ContactBuffer::default();
        let mut last: Vec<Option<(usize, Contact)>> = vec![None; links];
        let (mut inserted_between, mut dropped_between) = (0, 0);
        for step in 0..3000 {
            let mut sensed = Vec::new();
            for l in 0..links {
                if rng.gen_bool(0.4) {
                    let force = rng.gen_range(0.0..1.0);
                    sensed.push(Contact {
                        force,
                        ..contact(l)
                    });
                }
            }
            for c in &sensed {
                last[c.link] = Some((step, c.clone()));
            }
            let before: Vec<usize> = held.contacts().iter().map(|c| c.link).collect();
            let now = held.update(&sensed, hold, &mut merged).to_vec();
            let expected: Vec<Contact> = last
                .iter()
                .flatten()
                .filter(|(seen, _)| step - seen <= hold as usize)
                .map(|(_, c)| c.clone())
                .collect();
            assert_eq!(now, expected, "step {step}");
            let links_now: Vec<usize> = now.iter().map(|c| c.link).collect();
            let inner = |a: &[usize], b: &[usize]| {
                a.iter()
                    .any(|l| !b.contains(l) && b.iter().any(|m| m < l) && b.iter().any(|m| m > l))
            };
            inserted_between += usize::from(inner(&links_now, &before));
            dropped_between += usize::from(inner(&before, &links_now));
        }
        // Links came and went between held ones, not only at the ends.
        assert!(inserted_between > 100 && dropped_between > 100);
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
