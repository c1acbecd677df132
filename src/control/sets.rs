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
    ///
    /// For robots of up to [`MASK_BITS`] links and joints the sets are built from bit masks
    /// ([`ContactSets::fill_by_masks`]), else by searching the lists
    /// ([`ContactSets::fill_by_search`]); both give the same sets.
    pub fn fill(
        &mut self,
        structure: &Structure,
        contact_links: &[usize],
        desired_links: &[usize],
        guided: bool,
    ) {
        if structure.links() <= MASK_BITS && structure.dof <= MASK_BITS {
            self.fill_by_masks(structure, contact_links, desired_links, guided);
        } else {
            self.fill_by_search(structure, contact_links, desired_links, guided);
        }
    }

    fn clear(&mut self) {
        for v in [
            &mut self.c_and_d,
            &mut self.c_minus_d,
            &mut self.d_minus_c,
            &mut self.k,
        ] {
            v.clear();
        }
    }

    /// [`ContactSets::fill`] with C and D as masks of links, and the joints on a used chain
    /// marked once per distinct parent joint of C ∪ D: S_i is symmetric (j is on a chain
    /// through i exactly when i is on a chain through j), so the joints i with some j ∈ S_i
    /// among those parents are the union of their S_j.
    fn fill_by_masks(
        &mut self,
        structure: &Structure,
        contact_links: &[usize],
        desired_links: &[usize],
        guided: bool,
    ) {
        self.clear();
        let n_links = structure.links();
        // Links past the robot's are in no set (the search finds them in none).
        let mask_of = |links: &[usize]| {
            links
                .iter()
                .filter(|&&l| l < n_links)
                .fold(0u64, |m, &l| m | 1 << l)
        };
        let (c, d) = (mask_of(contact_links), mask_of(desired_links));
        let mut parents = 0u64;
        let mut rest = c | d;
        while rest != 0 {
            let l = rest.trailing_zeros() as usize;
            rest &= rest - 1;
            let bit = 1u64 << l;
            match (c & bit != 0, d & bit != 0) {
                (true, true) => self.c_and_d.push(l),
                (true, false) => self.c_minus_d.push(l),
                _ => self.d_minus_c.push(l),
            }
            if let Some(j) = structure.parent[l] {
                parents |= 1 << j;
            }
        }
        let dof = structure.dof;
        let mut on_used_chain = [false; MASK_BITS];
        let used = &mut on_used_chain[..dof];
        while parents != 0 {
            let j = parents.trailing_zeros() as usize;
            parents &= parents - 1;
            for (u, &s) in used.iter_mut().zip(&structure.same_chain[j][..dof]) {
                *u |= s;
            }
        }
        let no_contact = contact_links.is_empty() && !guided;
        self.k
            .extend((0..dof).filter(|&i| no_contact || !on_used_chain[i]));
    }

    /// [`ContactSets::fill`] by searching the lists for every link and joint.
    fn fill_by_search(
        &mut self,
        structure: &Structure,
        contact_links: &[usize],
        desired_links: &[usize],
        guided: bool,
    ) {
        self.clear();
        let n_links = structure.links();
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

/// Links and joints a robot may have for the sets to be built from bit masks.
const MASK_BITS: usize = 64;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{robot_spec, HandKind};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn masks_and_searches_give_the_same_sets() {
        let structure = Structure::new(&robot_spec(HandKind::Allegro));
        let links = structure.links();
        let mut rng = ChaCha8Rng::seed_from_u64(16);
        // Random lists, unsorted, with repeats.
        let list = |rng: &mut ChaCha8Rng| -> Vec<usize> {
            let len = rng.gen_range(0..links);
            (0..len).map(|_| rng.gen_range(0..links)).collect()
        };
        let (mut by_masks, mut by_search) = (ContactSets::default(), ContactSets::default());
        let mut kinds = [0; 4];
        for case in 0..2000 {
            let (mut c, d) = (list(&mut rng), list(&mut rng));
            if case % 5 == 0 {
                c.clear();
            }
            let guided = case % 3 == 0;
            by_masks.fill_by_masks(&structure, &c, &d, guided);
            by_search.fill_by_search(&structure, &c, &d, guided);
            assert_eq!(by_masks, by_search, "C {c:?}, D {d:?}, guided {guided}");
            for (k, set) in [
                &by_masks.c_and_d,
                &by_masks.c_minus_d,
                &by_masks.d_minus_c,
                &by_masks.k,
            ]
            .iter()
            .enumerate()
            {
                kinds[k] += usize::from(!set.is_empty());
            }
        }
        // Every set was empty in some cases and not in others.
        assert!(kinds.iter().all(|&n| n > 100 && n < 2000), "{kinds:?}");
    }
}
