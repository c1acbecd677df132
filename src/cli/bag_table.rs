//! [`Rows`] and [`Table`]: what `palpate bag export` ([`super::bag_export`]) needs from an
//! output format, implemented by CSV ([`super::bag_csv`]) and Parquet
//! ([`super::bag_parquet`]); the export drives them and they import only this.
use palpate::bag::{Leaf, TopicSchema};

use super::CliError;

/// Rows being built, leaf by leaf: one batch, turned into text or columns by a worker.
pub(super) trait Rows: Send + Sized {
    /// Room for `rows` rows of `schema`'s columns.
    fn new(schema: &TopicSchema, rows: usize) -> Self;
    /// Starts a row. `ordered`: its cells will come in increasing column order.
    fn begin_row(&mut self, time_ns: u64, ordered: bool);
    /// A cell of the row being built (at most one per column).
    fn cell(&mut self, column: usize, leaf: Leaf<'_>);
    /// Ends the row; columns without a cell are empty.
    fn end_row(&mut self);
}

/// What turns batches of rows into the file: shared by the workers, which encode their
/// batches, and the writer, which writes them in order.
pub(super) trait Table: Sync {
    /// The rows it writes.
    type Rows: Rows;
    /// A batch encoded, ready to be written.
    type Part: Send;
    /// Messages per batch.
    fn batch(&self) -> usize;
    /// Encodes one batch (on a worker).
    fn encode(&self, rows: Self::Rows) -> Result<Self::Part, CliError>;
    /// Writes one encoded batch (on the writer, in the bag's order).
    fn write(&self, part: Self::Part) -> Result<(), CliError>;
    /// Writes the end of the file.
    fn finish(&self) -> Result<(), CliError>;
}
