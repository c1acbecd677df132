//! The Parquet table of `bag export` ([`super::bag_export`]): one typed column builder per
//! column, filled as the leaves arrive, one row group every `row_group` rows, encoded by
//! polars on the worker that built it and written (its pages compressed with zstd, as
//! palpate's other Parquet files) in order.
//!
//! Column types follow the schema's (from the first message that had the column):
//! `time_ns` UInt64, integers widened to Int64 or UInt64 keeping their sign, `float32`
//! Float32, `float64` Float64, strings String, byte arrays Binary, `bool` Boolean. A column
//! the message lacks is null, and so is a cell whose leaf does not fit the column's type
//! (a signed integer in an unsigned column, a float in an integer one).
use std::io::Write;
use std::path::{Path, PathBuf};

use palpate::bag::{ColumnType, Leaf, TopicSchema};
use polars::io::parquet::write::{BatchedWriter, RowGroupIterColumns};
use polars::prelude::{
    BinaryChunkedBuilder, BooleanChunkedBuilder, ChunkedArray, ChunkedBuilder, Column, DataFrame,
    Float32Type, Float64Type, Int64Type, IntoSeries, NamedFrom, PlSmallStr, PolarsError,
    PolarsNumericType, PolarsResult, Series, StringChunkedBuilder, UInt64Type,
};

use super::bag_table::{Rows, Table};
use super::CliError;

/// A column of numbers: its values, and which are null once one is (a column without
/// nulls becomes its array without a copy).
struct Numbers<T> {
    name: PlSmallStr,
    values: Vec<T>,
    valid: Option<Vec<bool>>,
}

impl<T: Copy + Default> Numbers<T> {
    fn new(name: PlSmallStr, rows: usize) -> Self {
        Numbers {
            name,
            values: Vec::with_capacity(rows),
            valid: None,
        }
    }

    fn push(&mut self, x: T) {
        self.values.push(x);
        if let Some(v) = &mut self.valid {
            v.push(true);
        }
    }

    fn push_null(&mut self) {
        let n = self.values.len();
        self.valid.get_or_insert_with(|| vec![true; n]).push(false);
        self.values.push(T::default());
    }
}

impl<T> Numbers<T>
where
    T: Copy + Default,
{
    fn finish<P>(self) -> Series
    where
        P: PolarsNumericType<Native = T>,
        ChunkedArray<P>: IntoSeries,
        Series: NamedFrom<Vec<Option<T>>, [Option<T>]>,
    {
        match self.valid {
            None => ChunkedArray::<P>::from_vec(self.name, self.values).into_series(),
            Some(valid) => {
                let cells: Vec<Option<T>> = self
                    .values
                    .into_iter()
                    .zip(valid)
                    .map(|(x, ok)| ok.then_some(x))
                    .collect();
                Series::new(self.name, cells)
            }
        }
    }
}

/// The builder of one column.
enum Builder {
    Bool(BooleanChunkedBuilder),
    Int(Numbers<i64>),
    UInt(Numbers<u64>),
    F32(Numbers<f32>),
    F64(Numbers<f64>),
    Str(StringChunkedBuilder),
    Bytes(BinaryChunkedBuilder),
}

impl Builder {
    fn new(name: &str, ty: ColumnType, rows: usize) -> Self {
        let name = name.into();
        match ty {
            ColumnType::Bool => Builder::Bool(BooleanChunkedBuilder::new(name, rows)),
            ColumnType::I8 | ColumnType::I16 | ColumnType::I32 | ColumnType::I64 => {
                Builder::Int(Numbers::new(name, rows))
            }
            ColumnType::U8 | ColumnType::U16 | ColumnType::U32 | ColumnType::U64 => {
                Builder::UInt(Numbers::new(name, rows))
            }
            ColumnType::F32 => Builder::F32(Numbers::new(name, rows)),
            ColumnType::F64 => Builder::F64(Numbers::new(name, rows)),
            ColumnType::String => Builder::Str(StringChunkedBuilder::new(name, rows)),
            ColumnType::Bytes => Builder::Bytes(BinaryChunkedBuilder::new(name, rows)),
        }
    }

    /// Appends a leaf, or a null when it does not fit the column.
    fn push(&mut self, leaf: Leaf<'_>) {
        match (self, leaf) {
            (Builder::F64(b), Leaf::F64(x)) => b.push(x),
            (Builder::Str(b), Leaf::Str(x)) => b.append_value(x),
            (Builder::Bool(b), Leaf::Bool(x)) => b.append_value(x),
            (Builder::Int(b), Leaf::I8(x)) => b.push(x.into()),
            (Builder::Int(b), Leaf::I16(x)) => b.push(x.into()),
            (Builder::Int(b), Leaf::I32(x)) => b.push(x.into()),
            (Builder::Int(b), Leaf::I64(x)) => b.push(x),
            (Builder::UInt(b), Leaf::U8(x)) => b.push(x.into()),
            (Builder::UInt(b), Leaf::U16(x)) => b.push(x.into()),
            (Builder::UInt(b), Leaf::U32(x)) => b.push(x.into()),
            (Builder::UInt(b), Leaf::U64(x)) => b.push(x),
            (Builder::F32(b), Leaf::F32(x)) => b.push(x),
            (Builder::Bytes(b), Leaf::Bytes(x)) => b.append_value(x),
            (b, _) => b.push_null(),
        }
    }

    fn push_null(&mut self) {
        match self {
            Builder::Bool(b) => b.append_null(),
            Builder::Int(b) => b.push_null(),
            Builder::UInt(b) => b.push_null(),
            Builder::F32(b) => b.push_null(),
            Builder::F64(b) => b.push_null(),
            Builder::Str(b) => b.append_null(),
            Builder::Bytes(b) => b.append_null(),
        }
    }

    fn finish(self) -> Column {
        Column::from(match self {
            Builder::Bool(b) => b.finish().into_series(),
            Builder::Int(b) => b.finish::<Int64Type>(),
            Builder::UInt(b) => b.finish::<UInt64Type>(),
            Builder::F32(b) => b.finish::<Float32Type>(),
            Builder::F64(b) => b.finish::<Float64Type>(),
            Builder::Str(b) => b.finish().into_series(),
            Builder::Bytes(b) => b.finish().into_series(),
        })
    }
}

/// The columns of one row group.
pub(super) struct ParquetRows {
    times: Vec<u64>,
    columns: Vec<Builder>,
    /// Per column, whether the row being built has its cell.
    filled: Vec<bool>,
}

impl Rows for ParquetRows {
    fn new(schema: &TopicSchema, rows: usize) -> Self {
        ParquetRows {
            times: Vec::with_capacity(rows),
            columns: builders(schema, rows),
            filled: vec![false; schema.columns().len()],
        }
    }

    fn begin_row(&mut self, time_ns: u64, _ordered: bool) {
        self.times.push(time_ns);
    }

    fn cell(&mut self, column: usize, leaf: Leaf<'_>) {
        if let (Some(b), Some(filled)) = (self.columns.get_mut(column), self.filled.get_mut(column))
        {
            if !*filled {
                b.push(leaf);
                *filled = true;
            }
        }
    }

    fn end_row(&mut self) {
        for (b, filled) in self.columns.iter_mut().zip(&mut self.filled) {
            if !*filled {
                b.push_null();
            }
            *filled = false;
        }
    }
}

fn builders(schema: &TopicSchema, rows: usize) -> Vec<Builder> {
    schema
        .columns()
        .iter()
        .map(|c| Builder::new(&c.name, c.ty, rows))
        .collect()
}

/// The rows built: `time_ns`, then the columns.
fn dataframe(rows: ParquetRows) -> PolarsResult<DataFrame> {
    let mut cols = Vec::with_capacity(rows.columns.len() + 1);
    cols.push(Column::from(Series::new(
        "time_ns".into(),
        rows.times.as_slice(),
    )));
    cols.extend(rows.columns.into_iter().map(Builder::finish));
    DataFrame::new(rows.times.len(), cols)
}

/// The Parquet table: a row group per batch.
pub(super) struct ParquetTable<W: Write> {
    writer: BatchedWriter<W>,
    topic: String,
    out: PathBuf,
    group: usize,
}

impl<W: Write> ParquetTable<W> {
    /// A table of `schema`'s columns written to `w` (the file `out`, of `topic`), in row
    /// groups of `group` rows.
    pub(super) fn new(
        w: W,
        schema: &TopicSchema,
        topic: &str,
        out: &Path,
        group: usize,
    ) -> Result<Self, CliError> {
        // The file's schema is that of the empty table.
        let empty = dataframe(ParquetRows::new(schema, 0)).map_err(|e| table_err(topic, e))?;
        let writer = palpate::metrics::dataframe::parquet_writer(w)
            .batched(empty.schema())
            .map_err(|e| write_err(out, e))?;
        Ok(ParquetTable {
            writer,
            topic: topic.to_string(),
            out: out.to_path_buf(),
            group,
        })
    }
}

fn table_err(topic: &str, e: PolarsError) -> CliError {
    CliError(format!("building the table of {topic}: {e}"))
}

fn write_err(out: &Path, e: PolarsError) -> CliError {
    CliError(format!("writing {}: {e}", out.display()))
}

impl<W: Write + Send> Table for ParquetTable<W> {
    type Rows = ParquetRows;
    type Part = Vec<RowGroupIterColumns<'static, PolarsError>>;

    fn batch(&self) -> usize {
        self.group
    }

    fn encode(&self, rows: ParquetRows) -> Result<Self::Part, CliError> {
        let df = dataframe(rows).map_err(|e| table_err(&self.topic, e))?;
        self.writer
            .encode_and_compress(&df)
            .collect::<PolarsResult<_>>()
            .map_err(|e| write_err(&self.out, e))
    }

    fn write(&self, part: Self::Part) -> Result<(), CliError> {
        self.writer
            .write_row_groups(part)
            .map_err(|e| write_err(&self.out, e))
    }

    fn finish(&self) -> Result<(), CliError> {
        self.writer.finish().map_err(|e| write_err(&self.out, e))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use polars::prelude::AnyValue;

    #[test]
    fn missing_and_mistyped_cells_are_null() {
        let mut s = TopicSchema::new();
        s.observe(&[
            ("i".to_string(), Leaf::I16(0)),
            ("u".to_string(), Leaf::U32(0)),
            ("s".to_string(), Leaf::Str("")),
        ]);
        let mut rows = ParquetRows::new(&s, 2);
        rows.begin_row(1, true);
        rows.cell(0, Leaf::I8(-3));
        rows.cell(1, Leaf::U64(u64::MAX));
        rows.cell(2, Leaf::Str("é"));
        rows.end_row();
        rows.begin_row(2, false);
        // A signed leaf in an unsigned column, nothing for the string.
        rows.cell(1, Leaf::I32(4));
        rows.cell(0, Leaf::I64(i64::MIN));
        rows.end_row();
        let df = dataframe(rows).unwrap();
        let cell = |c: &str, i: usize| df.column(c).unwrap().get(i).unwrap().into_static();
        assert_eq!(cell("time_ns", 1), AnyValue::UInt64(2));
        assert_eq!(cell("i", 0), AnyValue::Int64(-3));
        assert_eq!(cell("i", 1), AnyValue::Int64(i64::MIN));
        assert_eq!(cell("u", 0), AnyValue::UInt64(u64::MAX));
        assert_eq!(cell("u", 1), AnyValue::Null);
        assert_eq!(cell("s", 0), AnyValue::StringOwned("é".into()));
        assert_eq!(cell("s", 1), AnyValue::Null);
    }
}
