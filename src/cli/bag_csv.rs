//! The CSV table of `bag export` ([`super::bag_export`]): a header line (`time_ns`, then
//! the column names), then one line per message, written as its leaves arrive.
//!
//! Cells: `true`/`false`, integers in decimal, floats as Rust's `Display` writes them (the
//! shortest text that reads back to the same float, [`super::float_text`]), strings quoted
//! when they hold a comma, quote or line break (RFC 4180), byte arrays as lowercase hex; a
//! column the message lacks is an empty field. A cell is written as its leaf's type, even
//! in a column whose type (from the first message that had it) differs.
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use palpate::bag::{Leaf, TopicSchema};

use super::bag_table::{Rows, Table};
use super::float_text;
use super::CliError;

/// A CSV field: quoted when it holds a comma, quote or line break (RFC 4180).
fn push_field(out: &mut Vec<u8>, s: &str) {
    if s.bytes().any(|c| matches!(c, b',' | b'"' | b'\n' | b'\r')) {
        out.push(b'"');
        out.extend_from_slice(s.replace('"', "\"\"").as_bytes());
        out.push(b'"');
    } else {
        out.extend_from_slice(s.as_bytes());
    }
}

fn push_int(out: &mut Vec<u8>, x: impl itoa::Integer) {
    out.extend_from_slice(itoa::Buffer::new().format(x).as_bytes());
}

/// Appends the text of a cell.
fn push_leaf(out: &mut Vec<u8>, leaf: Leaf<'_>) {
    const HEX: &[u8; 16] = b"0123456789abcdef";
    match leaf {
        Leaf::Bool(b) => out.extend_from_slice(if b { b"true" } else { b"false" }),
        Leaf::I8(x) => push_int(out, x),
        Leaf::I16(x) => push_int(out, x),
        Leaf::I32(x) => push_int(out, x),
        Leaf::I64(x) => push_int(out, x),
        Leaf::U8(x) => push_int(out, x),
        Leaf::U16(x) => push_int(out, x),
        Leaf::U32(x) => push_int(out, x),
        Leaf::U64(x) => push_int(out, x),
        Leaf::F32(x) => float_text::push(out, x),
        Leaf::F64(x) => float_text::push(out, x),
        Leaf::Str(s) => push_field(out, s),
        Leaf::Bytes(b) => {
            for &byte in b {
                out.push(HEX[usize::from(byte >> 4)]);
                out.push(HEX[usize::from(byte & 15)]);
            }
        }
    }
}

/// Lines of the CSV table, for a batch of messages.
pub(super) struct CsvRows {
    columns: usize,
    /// The lines.
    text: Vec<u8>,
    /// Whether the row's cells come in column order (written as they come), or not (kept
    /// in `cells` until the row ends).
    ordered: bool,
    /// The next column of an ordered row.
    next: usize,
    /// The text of each cell of an unordered row: its range in `cell_text`.
    cells: Vec<Option<(usize, usize)>>,
    cell_text: Vec<u8>,
}

impl Rows for CsvRows {
    fn new(schema: &TopicSchema, rows: usize) -> Self {
        let columns = schema.columns().len();
        CsvRows {
            columns,
            // About 20 bytes a cell.
            text: Vec::with_capacity(rows.saturating_mul(columns + 1).saturating_mul(20)),
            ordered: true,
            next: 0,
            cells: Vec::new(),
            cell_text: Vec::new(),
        }
    }

    fn begin_row(&mut self, time_ns: u64, ordered: bool) {
        push_int(&mut self.text, time_ns);
        self.ordered = ordered;
        self.next = 0;
        if !ordered {
            self.cells.clear();
            self.cells.resize(self.columns, None);
            self.cell_text.clear();
        }
    }

    fn cell(&mut self, column: usize, leaf: Leaf<'_>) {
        if !self.ordered {
            if let Some(cell) = self.cells.get_mut(column) {
                let start = self.cell_text.len();
                push_leaf(&mut self.cell_text, leaf);
                *cell = Some((start, self.cell_text.len()));
            }
        } else if column >= self.next {
            // The fields up to this one.
            match column + 1 - self.next {
                1 => self.text.push(b','),
                commas => self.text.resize(self.text.len() + commas, b','),
            }
            push_leaf(&mut self.text, leaf);
            self.next = column + 1;
        }
    }

    fn end_row(&mut self) {
        if self.ordered {
            let commas = self.columns.saturating_sub(self.next);
            self.text.resize(self.text.len() + commas, b',');
        } else {
            for cell in &self.cells {
                self.text.push(b',');
                if let Some((a, b)) = *cell {
                    self.text.extend_from_slice(&self.cell_text[a..b]);
                }
            }
        }
        self.text.push(b'\n');
    }
}

/// The CSV table: the header, then the lines.
pub(super) struct CsvTable<W: Write> {
    w: Mutex<W>,
    out: PathBuf,
    batch: usize,
}

impl<W: Write + Send> CsvTable<W> {
    /// A table of `schema`'s columns written to `w` (the file `out`), its header written,
    /// its lines made `batch` at a time.
    pub(super) fn new(
        mut w: W,
        schema: &TopicSchema,
        out: &Path,
        batch: usize,
    ) -> Result<Self, CliError> {
        let mut line = b"time_ns".to_vec();
        for c in schema.columns() {
            line.push(b',');
            push_field(&mut line, &c.name);
        }
        line.push(b'\n');
        w.write_all(&line).map_err(|e| write_err(out, &e))?;
        Ok(CsvTable {
            w: Mutex::new(w),
            out: out.to_path_buf(),
            batch,
        })
    }
}

fn write_err(out: &Path, e: &dyn std::fmt::Display) -> CliError {
    CliError(format!("writing {}: {e}", out.display()))
}

impl<W: Write + Send> Table for CsvTable<W> {
    type Rows = CsvRows;
    type Part = Vec<u8>;

    fn batch(&self) -> usize {
        self.batch
    }

    fn encode(&self, rows: CsvRows) -> Result<Vec<u8>, CliError> {
        Ok(rows.text)
    }

    fn write(&self, text: Vec<u8>) -> Result<(), CliError> {
        let mut w = self
            .w
            .lock()
            .map_err(|_| write_err(&self.out, &"a writer panicked"))?;
        w.write_all(&text).map_err(|e| write_err(&self.out, &e))
    }

    fn finish(&self) -> Result<(), CliError> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schema() -> TopicSchema {
        let mut s = TopicSchema::new();
        s.observe(&[
            ("a".to_string(), Leaf::F64(0.0)),
            ("b,c".to_string(), Leaf::Str("")),
            ("d".to_string(), Leaf::Bytes(&[])),
            ("e".to_string(), Leaf::U8(0)),
        ]);
        s
    }

    #[test]
    fn cells_in_any_order_give_the_same_line() {
        let s = schema();
        let cells = [
            (3, Leaf::I32(-7)),
            (0, Leaf::F64(1e21)),
            (1, Leaf::Str("x\"y")),
            (2, Leaf::Bytes(&[0, 0xab])),
        ];
        let mut ordered = CsvRows::new(&s, 2);
        let mut unordered = CsvRows::new(&s, 2);
        ordered.begin_row(5, true);
        let mut sorted = cells;
        sorted.sort_by_key(|(c, _)| *c);
        for (c, l) in sorted {
            ordered.cell(c, l);
        }
        ordered.end_row();
        unordered.begin_row(5, false);
        for (c, l) in cells {
            unordered.cell(c, l);
        }
        unordered.end_row();
        let line = "5,1000000000000000000000,\"x\"\"y\",00ab,-7\n";
        assert_eq!(String::from_utf8(ordered.text.clone()).unwrap(), line);
        assert_eq!(String::from_utf8(unordered.text).unwrap(), line);
        // Columns without a cell are empty fields, in both kinds of rows.
        ordered.begin_row(6, true);
        ordered.cell(1, Leaf::Bool(true));
        ordered.end_row();
        let mut sparse = CsvRows::new(&s, 1);
        sparse.begin_row(6, false);
        sparse.cell(1, Leaf::Bool(true));
        sparse.end_row();
        assert!(String::from_utf8(ordered.text)
            .unwrap()
            .ends_with("\n6,,true,,\n"));
        assert_eq!(String::from_utf8(sparse.text).unwrap(), "6,,true,,\n");
    }
}
