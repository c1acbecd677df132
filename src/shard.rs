//! Shards: a fixed, stable split of a set of named work items (the runs of an experiment
//! grid, the logs of a replay) into `N` parts, so that `N` processes — the tasks of a SLURM
//! job array, GNU parallel's jobs, a Kubernetes Indexed Job's pods — each do one part
//! without talking to each other.
//!
//! An item's shard is `fnv1a64(name) mod N`, where `name` is the item's stable name (a
//! run's log file name, a log's path relative to its folder) and FNV-1a is the 64-bit
//! Fowler–Noll–Vo hash (offset basis `0xcbf29ce484222325`, prime `0x100000001b3`) over the
//! name's UTF-8 bytes. The assignment depends on the name and `N` alone: not on the other
//! items, their order, the machine, the program's build or any scheduling. The price is
//! the balance of a hash: with about as many shards as items, some shards are empty and
//! others hold two or three items (see the book's "Running on a cluster").
//!
//! This module only computes; it never runs anything.
use std::fmt;
use std::str::FromStr;

/// FNV-1a's 64-bit offset basis.
const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
/// FNV-1a's 64-bit prime.
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

/// The 64-bit FNV-1a hash of `bytes`.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(FNV_OFFSET, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(FNV_PRIME)
    })
}

/// The shard (`0..count`) of the item called `name` among `count` shards. `count` 0 is
/// treated as 1.
pub fn shard_of(name: &str, count: usize) -> usize {
    (fnv1a64(name.as_bytes()) % count.max(1) as u64) as usize
}

/// Why a `K/N` shard could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    /// Not of the form `K/N` with two unsigned integers.
    #[error("shard `{text}` is not K/N with K and N whole numbers (e.g. 0/4)")]
    Syntax {
        /// What was given.
        text: String,
    },
    /// `N` is zero.
    #[error("shard `{text}`: the number of shards N must be at least 1")]
    NoShards {
        /// What was given.
        text: String,
    },
    /// `K` is not below `N` (shards count from 0).
    #[error("shard `{text}`: K = {index} must be below N = {count} (shards are 0..N-1)")]
    OutOfRange {
        /// What was given.
        text: String,
        /// K.
        index: usize,
        /// N.
        count: usize,
    },
}

/// Shard `index` of `count` (`K/N` on the command line, `0 <= K < N`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Shard {
    /// K, from 0.
    pub index: usize,
    /// N, at least 1.
    pub count: usize,
}

impl Shard {
    /// Shard `index` of `count`, checked.
    pub fn new(index: usize, count: usize) -> Result<Self, ShardError> {
        format!("{index}/{count}").parse()
    }

    /// The whole set as one shard (`0/1`).
    pub fn all() -> Self {
        Shard { index: 0, count: 1 }
    }

    /// Whether the item called `name` belongs to this shard.
    pub fn contains(&self, name: &str) -> bool {
        shard_of(name, self.count) == self.index
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = ShardError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let text = s.to_string();
        let syntax = || ShardError::Syntax { text: text.clone() };
        let (k, n) = s.trim().split_once('/').ok_or_else(syntax)?;
        let whole = |x: &str| -> Result<usize, ShardError> {
            let x = x.trim();
            if x.is_empty() || !x.bytes().all(|b| b.is_ascii_digit()) {
                return Err(syntax());
            }
            x.parse().map_err(|_| syntax())
        };
        let (index, count) = (whole(k)?, whole(n)?);
        if count == 0 {
            return Err(ShardError::NoShards { text });
        }
        if index >= count {
            return Err(ShardError::OutOfRange { text, index, count });
        }
        Ok(Shard { index, count })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_matches_the_reference_vectors() {
        // From the FNV reference test suite (draft-eastlake-fnv).
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
    }

    #[test]
    fn shards_parse_and_reject_bad_input() {
        assert_eq!(
            "3/8".parse::<Shard>().unwrap(),
            Shard { index: 3, count: 8 }
        );
        assert_eq!(" 0/1 ".parse::<Shard>().unwrap(), Shard::all());
        assert!(matches!(
            "3/2".parse::<Shard>(),
            Err(ShardError::OutOfRange {
                index: 3,
                count: 2,
                ..
            })
        ));
        assert!(matches!(
            "0/0".parse::<Shard>(),
            Err(ShardError::NoShards { .. })
        ));
        for bad in ["", "3", "a/2", "1/b", "-1/2", "1/2/3", "+1/2", "1.0/2"] {
            assert!(
                matches!(bad.parse::<Shard>(), Err(ShardError::Syntax { .. })),
                "{bad}"
            );
        }
        assert_eq!(Shard::new(1, 4).unwrap().to_string(), "1/4");
    }

    #[test]
    fn every_name_is_in_exactly_one_shard() {
        let names: Vec<String> = (0..200).map(|i| format!("run_{i}.mcap")).collect();
        for n in 1..=8 {
            for name in &names {
                let holders = (0..n)
                    .filter(|&k| Shard::new(k, n).unwrap().contains(name))
                    .count();
                assert_eq!(holders, 1, "{name} with {n} shards");
            }
        }
    }
}
