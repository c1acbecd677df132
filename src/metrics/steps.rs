//! [`StepTable`]: per-step statistics of a run, one row per control step, stored in columns.
//!
//! Each row is computed from one [`StepFrame`] alone:
//!
//! | column                | type          | meaning                                                  |
//! |-----------------------|---------------|----------------------------------------------------------|
//! | `step`                | `u64`         | step index from the start of the run                     |
//! | `t`                   | `f64`         | simulation time (s)                                      |
//! | `phase`               | `String`      | phase of the higher-level controller                     |
//! | `contacts`            | `u32`         | tactile contacts (one per link)                          |
//! | `desired_contacts`    | `u32`         | contacts on a desired-contact link (C∩D)                 |
//! | `undesired_contacts`  | `u32`         | contacts on any other link (C\D)                         |
//! | `max_force`           | `Option<f64>` | largest normal force of the step's contacts (N)          |
//! | `avg_force`           | `Option<f64>` | mean normal force of the step's contacts (N)             |
//! | `undesired_force_max` | `Option<f64>` | largest normal force of the step's undesired contacts (N)|
//!
//! Desired and undesired are told apart by
//! [`ContactRecord::desired`](crate::log::ContactRecord::desired), which the recorder sets
//! from C∩D, so `desired_contacts + undesired_contacts == contacts`.
//!
//! **Steps without contact** have `None` forces (`None` for `undesired_force_max` when the
//! step has no undesired contact), never 0 and never NaN: a force of 0 N would bias the
//! force statistics towards zero, and NaN is what the log decoder makes of a broken
//! (non-finite) sensor reading, which must stay distinguishable from "no contact". The
//! force statistics of the paper (and of [`super::SummaryBuilder`]) are over the steps in
//! contact, that is over the `Some` values. The forces are computed exactly as
//! [`super::SummaryBuilder`] does (maximum by `f64::max` folding, mean as sum over count),
//! so both give the same figures.
//!
//! The table is built streaming ([`StepTable::push`] one frame at a time, or
//! [`StepTable::from_log`] straight from a file), and keeps only these columns, never the
//! frames.
//!
//! The same table as a polars `DataFrame` is [`StepTable::to_dataframe`] (in
//! [`super::dataframe`]): every column is a `Vec` of a primitive type (`Option<f64>`
//! becomes a nullable `Float64` column), with the names [`StepTable::COLUMNS`] (also the
//! CSV header of [`super::export`]).
//!
//! This module only reduces frames to rows; it must not aggregate over steps (see
//! [`super::aggregate`]) nor write files (see [`super::export`]).
use std::borrow::Borrow;
use std::path::{Path, PathBuf};

use crate::log::{LogError, LogReader, RunFooter, RunHeader, StepContacts, StepFrame};

pub use crate::log::step_row::{max_and_mean, max_and_mean_force, StepRow};

/// A column of a [`StepTable`] holding numbers, for statistics and plots.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum StepColumn {
    /// [`StepTable::contacts`].
    Contacts,
    /// [`StepTable::desired_contacts`].
    DesiredContacts,
    /// [`StepTable::undesired_contacts`].
    UndesiredContacts,
    /// [`StepTable::max_force`].
    MaxForce,
    /// [`StepTable::avg_force`].
    AvgForce,
    /// [`StepTable::undesired_force_max`].
    UndesiredForceMax,
}

impl StepColumn {
    /// Every numeric column.
    pub const ALL: [StepColumn; 6] = [
        StepColumn::Contacts,
        StepColumn::DesiredContacts,
        StepColumn::UndesiredContacts,
        StepColumn::MaxForce,
        StepColumn::AvgForce,
        StepColumn::UndesiredForceMax,
    ];

    /// The column's name in [`StepTable::COLUMNS`].
    pub fn name(self) -> &'static str {
        match self {
            StepColumn::Contacts => "contacts",
            StepColumn::DesiredContacts => "desired_contacts",
            StepColumn::UndesiredContacts => "undesired_contacts",
            StepColumn::MaxForce => "max_force",
            StepColumn::AvgForce => "avg_force",
            StepColumn::UndesiredForceMax => "undesired_force_max",
        }
    }

    /// Unit of the values (`N` for forces, empty for counts).
    pub fn unit(self) -> &'static str {
        match self {
            StepColumn::Contacts | StepColumn::DesiredContacts | StepColumn::UndesiredContacts => {
                ""
            }
            StepColumn::MaxForce | StepColumn::AvgForce | StepColumn::UndesiredForceMax => "N",
        }
    }

    /// Whether the column is a force, defined only on some steps.
    pub fn is_force(self) -> bool {
        !self.unit().is_empty()
    }
}

/// Per-step statistics of a run, in columns (see the [module documentation](self)). All
/// columns have [`StepTable::len`] entries.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepTable {
    /// Step index.
    pub step: Vec<u64>,
    /// Time (s).
    pub t: Vec<f64>,
    /// Phase name.
    pub phase: Vec<String>,
    /// Contacts.
    pub contacts: Vec<u32>,
    /// Desired contacts (C∩D).
    pub desired_contacts: Vec<u32>,
    /// Undesired contacts (C\D).
    pub undesired_contacts: Vec<u32>,
    /// Largest contact force (N), `None` without contact.
    pub max_force: Vec<Option<f64>>,
    /// Mean contact force (N), `None` without contact.
    pub avg_force: Vec<Option<f64>>,
    /// Largest undesired contact force (N), `None` without undesired contact.
    pub undesired_force_max: Vec<Option<f64>>,
}

impl StepTable {
    /// Column names, in order (the CSV header).
    pub const COLUMNS: [&'static str; 9] = [
        "step",
        "t",
        "phase",
        "contacts",
        "desired_contacts",
        "undesired_contacts",
        "max_force",
        "avg_force",
        "undesired_force_max",
    ];

    /// An empty table.
    pub fn new() -> Self {
        Self::default()
    }

    /// The table of a sequence of frames (owned or borrowed).
    pub fn from_frames<I>(frames: I) -> Self
    where
        I: IntoIterator,
        I::Item: Borrow<StepFrame>,
    {
        let mut table = StepTable::new();
        for f in frames {
            table.push(f.borrow());
        }
        table
    }

    /// Reads the steps of `reader` to the end (decoding only the fields the rows need). A
    /// damaged log gives the rows up to the damage and the damage.
    pub fn from_reader<R: std::io::Read>(reader: &mut LogReader<R>) -> (Self, Option<LogError>) {
        let mut table = StepTable::new();
        while let Some(step) = reader.next_step_as::<StepContacts>() {
            match step {
                Ok(f) => table.push_row(StepRow::of_contacts(&f)),
                Err(e) => return (table, Some(e)),
            }
        }
        (table, None)
    }

    /// Reads a log file, streaming it: the table, the run's header and, for a damaged log
    /// (truncated or corrupt), the damage, after which nothing was read. A log that cannot
    /// be opened or has no header is an error.
    pub fn from_log(
        path: impl AsRef<Path>,
    ) -> Result<(StepTable, RunHeader, Option<LogError>), LogError> {
        let run = RunSteps::load(path)?;
        Ok((run.table, run.header, run.damage))
    }

    /// Appends the row of one frame.
    pub fn push(&mut self, f: &StepFrame) {
        self.push_row(StepRow::of(f));
    }

    /// Appends a row.
    pub fn push_row(&mut self, r: StepRow) {
        self.step.push(r.step);
        self.t.push(r.t);
        self.phase.push(r.phase);
        self.contacts.push(r.contacts);
        self.desired_contacts.push(r.desired_contacts);
        self.undesired_contacts.push(r.undesired_contacts);
        self.max_force.push(r.max_force);
        self.avg_force.push(r.avg_force);
        self.undesired_force_max.push(r.undesired_force_max);
    }

    /// Number of rows (steps).
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether the table has no row.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Row `i`, if there is one.
    pub fn row(&self, i: usize) -> Option<StepRow> {
        (i < self.len()).then(|| StepRow {
            step: self.step[i],
            t: self.t[i],
            phase: self.phase[i].clone(),
            contacts: self.contacts[i],
            desired_contacts: self.desired_contacts[i],
            undesired_contacts: self.undesired_contacts[i],
            max_force: self.max_force[i],
            avg_force: self.avg_force[i],
            undesired_force_max: self.undesired_force_max[i],
        })
    }

    /// The rows in order.
    pub fn rows(&self) -> impl Iterator<Item = StepRow> + '_ {
        (0..self.len()).filter_map(|i| self.row(i))
    }

    /// Steps with at least one contact.
    pub fn steps_in_contact(&self) -> usize {
        self.contacts.iter().filter(|&&c| c > 0).count()
    }

    /// The defined values of a numeric column, as `f64`, in step order: every step for the
    /// counts, the steps where the force is defined for the forces.
    pub fn values(&self, col: StepColumn) -> Vec<f64> {
        let counts = |v: &[u32]| v.iter().map(|&c| f64::from(c)).collect();
        let forces = |v: &[Option<f64>]| v.iter().flatten().copied().collect();
        match col {
            StepColumn::Contacts => counts(&self.contacts),
            StepColumn::DesiredContacts => counts(&self.desired_contacts),
            StepColumn::UndesiredContacts => counts(&self.undesired_contacts),
            StepColumn::MaxForce => forces(&self.max_force),
            StepColumn::AvgForce => forces(&self.avg_force),
            StepColumn::UndesiredForceMax => forces(&self.undesired_force_max),
        }
    }

    /// Row `i` of a numeric column (`None` out of range or where a force is undefined).
    pub fn value(&self, col: StepColumn, i: usize) -> Option<f64> {
        match col {
            StepColumn::Contacts => self.contacts.get(i).map(|&c| f64::from(c)),
            StepColumn::DesiredContacts => self.desired_contacts.get(i).map(|&c| f64::from(c)),
            StepColumn::UndesiredContacts => self.undesired_contacts.get(i).map(|&c| f64::from(c)),
            StepColumn::MaxForce => self.max_force.get(i).copied().flatten(),
            StepColumn::AvgForce => self.avg_force.get(i).copied().flatten(),
            StepColumn::UndesiredForceMax => self.undesired_force_max.get(i).copied().flatten(),
        }
    }
}

impl<F: Borrow<StepFrame>> FromIterator<F> for StepTable {
    fn from_iter<I: IntoIterator<Item = F>>(iter: I) -> Self {
        StepTable::from_frames(iter)
    }
}

impl<F: Borrow<StepFrame>> Extend<F> for StepTable {
    fn extend<I: IntoIterator<Item = F>>(&mut self, iter: I) {
        for f in iter {
            self.push(f.borrow());
        }
    }
}

/// A run read back from its log: where it came from, its header and footer, its
/// [`StepTable`], and the damage that stopped the reading, if any.
#[derive(Debug)]
pub struct RunSteps {
    /// The log file.
    pub path: PathBuf,
    /// The run's header.
    pub header: RunHeader,
    /// The run's footer (`None` for a killed run or a damaged log).
    pub footer: Option<RunFooter>,
    /// The per-step table.
    pub table: StepTable,
    /// Damage (truncation, corruption) after which nothing was read.
    pub damage: Option<LogError>,
}

impl RunSteps {
    /// Reads a log file, streaming it (see [`StepTable::from_log`]).
    pub fn load(path: impl AsRef<Path>) -> Result<RunSteps, LogError> {
        let path = path.as_ref();
        let mut reader = LogReader::open(path)?;
        let (table, damage) = StepTable::from_reader(&mut reader);
        Ok(RunSteps {
            path: path.to_path_buf(),
            header: reader.header().clone(),
            footer: reader.footer().cloned(),
            table,
            damage,
        })
    }
}
