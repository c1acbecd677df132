//! A list of contacts copied into storage that is kept when the list is cleared, so that
//! refilling it every step with contacts of the same robot allocates nothing.
use nalgebra::{DMatrix, Vector3};

use super::Contact;

/// Copies `src` into `dst`, reusing `dst`'s Jacobian buffer when the shapes match.
pub fn assign_contact(dst: &mut Contact, src: &Contact) {
    dst.link = src.link;
    dst.pos = src.pos;
    dst.normal = src.normal;
    dst.force = src.force;
    if dst.jac.shape() == src.jac.shape() {
        dst.jac.as_mut_slice().copy_from_slice(src.jac.as_slice());
    } else {
        dst.jac = src.jac.clone();
    }
}

/// Contacts in reused storage: entries past the length keep their buffers for later.
/// Two buffers are equal when their contacts are.
#[derive(Debug, Clone, Default)]
pub struct ContactBuffer {
    items: Vec<Contact>,
    len: usize,
}

impl PartialEq for ContactBuffer {
    fn eq(&self, other: &Self) -> bool {
        self.as_slice() == other.as_slice()
    }
}

impl ContactBuffer {
    /// Makes room for `count` contacts with 3×`dof` Jacobians.
    pub fn reserve(&mut self, count: usize, dof: usize) {
        while self.items.len() < count {
            self.items.push(Contact {
                link: 0,
                pos: Vector3::zeros(),
                normal: Vector3::zeros(),
                force: 0.0,
                jac: DMatrix::zeros(3, dof),
            });
        }
    }

    /// Empties the list (the storage stays).
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Appends a copy of `c`.
    pub fn push(&mut self, c: &Contact) {
        if self.len < self.items.len() {
            assign_contact(&mut self.items[self.len], c);
        } else {
            self.items.push(c.clone());
        }
        self.len += 1;
    }

    /// Inserts a copy of `c` at `index` (≤ the length), shifting the later contacts.
    pub fn insert(&mut self, index: usize, c: &Contact) {
        self.push(c);
        self.items[index..self.len].rotate_right(1);
    }

    /// Keeps the first `len` contacts (the storage stays).
    pub fn truncate(&mut self, len: usize) {
        self.len = self.len.min(len);
    }

    /// Number of contacts.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there is no contact.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The contacts.
    pub fn as_slice(&self) -> &[Contact] {
        &self.items[..self.len]
    }

    /// The contacts, mutably.
    pub fn as_mut_slice(&mut self) -> &mut [Contact] {
        &mut self.items[..self.len]
    }

    /// Sorts by link (stably) and keeps the first contact of every link.
    pub fn sort_dedup_by_link(&mut self) {
        let s = &mut self.items[..self.len];
        s.sort_by_key(|c| c.link);
        let mut kept = 0;
        for r in 0..s.len() {
            if kept == 0 || s[kept - 1].link != s[r].link {
                s.swap(kept, r);
                kept += 1;
            }
        }
        self.len = kept;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn contact(link: usize, force: f64) -> Contact {
        Contact {
            link,
            pos: Vector3::zeros(),
            normal: Vector3::z(),
            force,
            jac: DMatrix::zeros(3, 2),
        }
    }

    #[test]
    fn sorting_keeps_the_first_contact_of_each_link_like_vec_dedup() {
        let input = [
            contact(4, 1.0),
            contact(2, 2.0),
            contact(4, 3.0),
            contact(1, 4.0),
        ];
        let mut expected = input.to_vec();
        expected.sort_by_key(|c| c.link);
        expected.dedup_by_key(|c| c.link);
        let mut b = ContactBuffer::default();
        for _ in 0..2 {
            b.clear();
            for c in &input {
                b.push(c);
            }
            b.sort_dedup_by_link();
            assert_eq!(b.as_slice(), expected.as_slice());
        }
    }
}
