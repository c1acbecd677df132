//! The contact sets of Table 1 (C∩D, C\D, D\C) and the joint set K of Eq. 13.
use super::Structure;

/// The sets of one step. Links and joints are listed in increasing index order.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ContactSets {
    /// C∩D: links in contact that host a desired contact point.
    pub c_and_d: Vec<usize>,
    /// C\D: links in contact that do not accept contacts.
    pub c_minus_d: Vec<usize>,
    /// D\C: links with a desired contact point not yet in contact.
    pub d_minus_c: Vec<usize>,
    /// K: joints on no chain that carries a contact or a desired contact point (all joints
    /// when there is no contact), Eq. 13.
    pub k: Vec<usize>,
}

impl ContactSets {
    /// Computes the sets from the links in contact (C) and the desired links (D).
    pub fn new(structure: &Structure, contact_links: &[usize], desired_links: &[usize]) -> Self {
        Self::with_guidance(structure, contact_links, desired_links, false)
    }

    /// The same, for a desired motion that is defined without contact
    /// ([`super::DesiredMotion::guides_without_contact`]): then K holds only the joints on
    /// no chain of C ∪ D, also when C = ∅.
    pub fn with_guidance(
        structure: &Structure,
        contact_links: &[usize],
        desired_links: &[usize],
        guided: bool,
    ) -> Self {
        let mut sets = ContactSets::default();
        sets.fill(structure, contact_links, desired_links, guided);
        sets
    }

    /// [`ContactSets::with_guidance`] into `self`, reusing its lists.
    pub fn fill(
        &mut self,
        structure: &Structure,
        contact_links: &[usize],
        desired_links: &[usize],
        guided: bool,
    ) {
        let n_links = structure.links();
        for v in [
            &mut self.c_and_d,
            &mut self.c_minus_d,
            &mut self.d_minus_c,
            &mut self.k,
        ] {
            v.clear();
        }
        let in_c = |l: &usize| contact_links.contains(l);
        let in_d = |l: &usize| desired_links.contains(l);
        for l in 0..n_links {
            match (in_c(&l), in_d(&l)) {
                (true, true) => self.c_and_d.push(l),
                (true, false) => self.c_minus_d.push(l),
                (false, true) => self.d_minus_c.push(l),
                (false, false) => {}
            }
        }
        let no_contact = contact_links.is_empty() && !guided;
        // Whether joint i shares a chain with the parent joint of a link in C ∪ D.
        let on_chain_of = |i: usize, links: &[usize]| {
            let same = &structure.same_chain[i];
            links
                .iter()
                .any(|&l| structure.parent[l].is_some_and(|j| same[j]))
        };
        for i in 0..structure.dof {
            let on_used_chain = on_chain_of(i, contact_links) || on_chain_of(i, desired_links);
            if no_contact || !on_used_chain {
                self.k.push(i);
            }
        }
    }
}
