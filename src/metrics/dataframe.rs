//! The per-step table as a polars [`DataFrame`]: one row per step, one column per quantity,
//! with the names and meanings of [`StepTable::COLUMNS`]. Counts are `UInt32`, the step
//! index `UInt64`, time and forces `Float64` (forces null on steps where they are
//! undefined), the phase a `String` column.
//!
//! Parquet files written from it ([`write_parquet`]) open in polars, pandas, DuckDB and
//! Arrow without palpate.
use std::io::Write;

use polars::prelude::{
    Column, DataFrame, NamedFrom, ParquetCompression, ParquetWriter, PolarsResult, Series,
};

use super::steps::StepTable;

impl StepTable {
    /// The table as a polars DataFrame (see the [module documentation](self)).
    pub fn to_dataframe(&self) -> PolarsResult<DataFrame> {
        let c = |name: &str, s: Series| Column::from(s.with_name(name.into()));
        let [step, t, phase, contacts, desired, undesired, max_force, avg_force, und_max] =
            StepTable::COLUMNS;
        DataFrame::new(
            self.len(),
            vec![
                c(step, Series::new("".into(), &self.step)),
                c(t, Series::new("".into(), &self.t)),
                c(phase, Series::new("".into(), &self.phase)),
                c(contacts, Series::new("".into(), &self.contacts)),
                c(desired, Series::new("".into(), &self.desired_contacts)),
                c(undesired, Series::new("".into(), &self.undesired_contacts)),
                c(max_force, Series::new("".into(), &self.max_force)),
                c(avg_force, Series::new("".into(), &self.avg_force)),
                c(und_max, Series::new("".into(), &self.undesired_force_max)),
            ],
        )
    }
}

/// Writes `df` as a Parquet file (zstd-compressed columns) into `w`.
pub fn write_parquet<W: Write>(df: &mut DataFrame, w: W) -> PolarsResult<u64> {
    parquet_writer(w).finish(df)
}

/// The Parquet writer of [`write_parquet`] (zstd), for writers that go on in row groups
/// (`ParquetWriter::batched`).
pub fn parquet_writer<W: Write>(w: W) -> ParquetWriter<W> {
    ParquetWriter::new(w).with_compression(ParquetCompression::Zstd(None))
}
