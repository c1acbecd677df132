//! ROS 2 SQLite storage (`.db3`): the `topics`, `messages` and (from ROS 2 Iron on)
//! `message_definitions` tables.
//!
//! The database is opened read-only and immutable (no lock, no journal), so a bag on a
//! read-only medium opens too. Topics come from `topics` (id, name, type,
//! serialization_format); definitions from `message_definitions` when present (`ros2msg`
//! only; `ros2idl` and empty ones fall back to the built-in table). Messages stream from one
//! query ordered by time stamp (by row id when the bag has no time stamp index, to avoid a
//! sort of the whole table), run on a helper thread that hands rows over in batches (at most
//! 1024 rows or about 4 MiB of data, two batches ahead): memory stays flat
//! whatever the bag's size, and dropping the iterator stops the thread.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver};

use rusqlite::types::ValueRef;
use rusqlite::{Connection as Db, OpenFlags};

use super::error::{BagError, BagResult};
use super::msgdef::Dialect;
use super::storage::FileSummary;
use super::Connection;

/// Rows handed over at once (a batch also ends at [`BATCH_BYTES`] of data).
const BATCH_ROWS: usize = 1024;
/// Data bytes handed over at once, at most (plus one row).
const BATCH_BYTES: usize = 4 << 20;
/// Batches handed over ahead of the consumer.
const CHANNEL_BATCHES: usize = 2;

type Row = (i64, u64, Vec<u8>);

/// SQLite page cache of the message query (bytes).
const PAGE_CACHE_BYTES: usize = 16 << 20;

/// An open `.db3` file.
#[derive(Debug)]
pub(crate) struct SqliteFile {
    path: PathBuf,
    by_time: bool,
}

fn sql_error(path: &Path, e: rusqlite::Error) -> BagError {
    BagError::Sqlite {
        path: path.to_path_buf(),
        detail: e.to_string(),
    }
}

/// `file:` URI of a path, percent-encoding what a URI would read otherwise.
fn uri(path: &Path) -> String {
    let mut out = String::from("file:");
    for b in path.as_os_str().as_encoded_bytes() {
        match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'/' | b'.' | b'_' | b'-' | b'~' => {
                out.push(*b as char)
            }
            _ => out.push_str(&format!("%{b:02X}")),
        }
    }
    out.push_str("?immutable=1");
    out
}

fn open_db(path: &Path) -> BagResult<Db> {
    let flags = OpenFlags::SQLITE_OPEN_READ_ONLY
        | OpenFlags::SQLITE_OPEN_URI
        | OpenFlags::SQLITE_OPEN_NO_MUTEX;
    Db::open_with_flags(uri(path), flags).map_err(|e| sql_error(path, e))
}

fn nonneg(path: &Path, t: i64) -> BagResult<u64> {
    u64::try_from(t).map_err(|_| BagError::Corrupt {
        path: path.to_path_buf(),
        offset: 0,
        detail: format!("negative message time stamp {t}"),
    })
}

impl SqliteFile {
    /// Opens a `.db3` file; with `count`, also counts its messages per topic.
    pub(crate) fn open(path: &Path, count: bool) -> BagResult<(Self, FileSummary)> {
        if !path.is_file() {
            return Err(BagError::Io {
                path: path.to_path_buf(),
                source: std::io::Error::new(std::io::ErrorKind::NotFound, "storage file not found"),
            });
        }
        let db = open_db(path)?;
        let e = |e| sql_error(path, e);
        let tables: Vec<String> = {
            let mut st = db
                .prepare("SELECT name FROM sqlite_master WHERE type = 'table'")
                .map_err(e)?;
            let rows = st.query_map([], |r| r.get::<_, String>(0)).map_err(e)?;
            rows.collect::<Result<_, _>>().map_err(e)?
        };
        let has = |t: &str| tables.iter().any(|n| n == t);
        if !has("messages") || !has("topics") {
            return Err(BagError::NotABag {
                path: path.to_path_buf(),
                detail: "an SQLite database without `messages` and `topics` tables".to_string(),
            });
        }
        // Definitions by type name (ROS 2 Iron and later).
        let mut defs: BTreeMap<String, String> = BTreeMap::new();
        if has("message_definitions") {
            let mut st = db
                .prepare("SELECT topic_type, encoding, encoded_message_definition FROM message_definitions ORDER BY id")
                .map_err(e)?;
            let rows = st
                .query_map([], |r| {
                    Ok((
                        r.get::<_, String>(0)?,
                        r.get::<_, String>(1)?,
                        r.get::<_, String>(2)?,
                    ))
                })
                .map_err(e)?;
            for row in rows {
                let (ty, encoding, text) = row.map_err(e)?;
                if encoding == "ros2msg" && !text.trim().is_empty() {
                    defs.entry(ty).or_insert(text);
                }
            }
        }
        let mut connections = Vec::new();
        {
            let mut st = db
                .prepare("SELECT id, name, type, serialization_format FROM topics ORDER BY id")
                .map_err(e)?;
            let rows = st
                .query_map([], |r| {
                    Ok((
                        r.get::<_, i64>(0)?,
                        r.get::<_, String>(1)?,
                        r.get::<_, String>(2)?,
                        r.get::<_, String>(3)?,
                    ))
                })
                .map_err(e)?;
            for row in rows {
                let (id, name, ty, format) = row.map_err(e)?;
                connections.push((
                    id,
                    Connection {
                        topic: name.as_str().into(),
                        definition: defs.get(&ty).cloned(),
                        msgtype: ty.as_str().into(),
                        serialization_format: format,
                        dialect: Dialect::Ros2,
                    },
                ));
            }
        }
        let by_time: bool = db
            .query_row(
                "SELECT count(*) FROM pragma_index_list('messages') AS il \
                 JOIN pragma_index_info(il.name) AS ii WHERE ii.seqno = 0 AND ii.name = 'timestamp'",
                [],
                |r| r.get::<_, i64>(0),
            )
            .map(|n| n > 0)
            .unwrap_or(false);
        let mut summary = FileSummary {
            connections,
            ..FileSummary::default()
        };
        if count {
            let mut counts = BTreeMap::new();
            let mut st = db
                .prepare("SELECT topic_id, count(*), min(timestamp), max(timestamp) FROM messages GROUP BY topic_id")
                .map_err(e)?;
            let rows = st
                .query_map([], |r| {
                    Ok((
                        r.get::<_, i64>(0)?,
                        r.get::<_, i64>(1)?,
                        r.get::<_, i64>(2)?,
                        r.get::<_, i64>(3)?,
                    ))
                })
                .map_err(e)?;
            for row in rows {
                let (id, n, lo, hi) = row.map_err(e)?;
                counts.insert(id, n.max(0) as u64);
                let (lo, hi) = (nonneg(path, lo)?, nonneg(path, hi)?);
                summary.start_ns = Some(summary.start_ns.map_or(lo, |s: u64| s.min(lo)));
                summary.end_ns = Some(summary.end_ns.map_or(hi, |s: u64| s.max(hi)));
            }
            summary.counts = Some(counts);
        }
        Ok((
            SqliteFile {
                path: path.to_path_buf(),
                by_time,
            },
            summary,
        ))
    }

    /// Streams the messages of the given topic ids (`None`: all).
    pub(crate) fn messages(&self, ids: Option<Vec<i64>>) -> BagResult<SqliteMessages> {
        let path = self.path.clone();
        let db = open_db(&path)?;
        // A time-ordered scan looks rows up by id through the time stamp index: a page cache
        // of 16 MiB (default 2 MiB) keeps those look-ups off the file for large bags.
        db.execute_batch(&format!("PRAGMA cache_size = -{}", PAGE_CACHE_BYTES >> 10))
            .map_err(|e| sql_error(&path, e))?;
        let filter = match &ids {
            None => String::new(),
            Some(ids) => format!(
                "WHERE topic_id IN ({})",
                ids.iter().map(i64::to_string).collect::<Vec<_>>().join(",")
            ),
        };
        let order = if self.by_time { "timestamp, id" } else { "id" };
        let sql =
            format!("SELECT topic_id, timestamp, data FROM messages {filter} ORDER BY {order}");
        // Fail here, not on the thread, for a query that cannot run.
        db.prepare(&sql).map_err(|e| sql_error(&path, e))?;
        let (tx, rx) = sync_channel::<BagResult<Vec<Row>>>(CHANNEL_BATCHES);
        std::thread::Builder::new()
            .name("bag-sqlite".to_string())
            .spawn(move || {
                let run = || -> BagResult<()> {
                    let e = |e| sql_error(&path, e);
                    let mut st = db.prepare(&sql).map_err(e)?;
                    let mut rows = st.query([]).map_err(e)?;
                    let (mut batch, mut bytes) = (Vec::with_capacity(BATCH_ROWS), 0usize);
                    while let Some(row) = rows.next().map_err(e)? {
                        let id: i64 = row.get(0).map_err(e)?;
                        let t = nonneg(&path, row.get(1).map_err(e)?)?;
                        let data = match row.get_ref(2).map_err(e)? {
                            ValueRef::Blob(b) | ValueRef::Text(b) => b.to_vec(),
                            ValueRef::Null => Vec::new(),
                            _ => {
                                return Err(BagError::Corrupt {
                                    path: path.clone(),
                                    offset: 0,
                                    detail: format!(
                                        "message data of topic id {id} at {t} ns is not a blob"
                                    ),
                                })
                            }
                        };
                        bytes += data.len();
                        batch.push((id, t, data));
                        if batch.len() >= BATCH_ROWS || bytes >= BATCH_BYTES {
                            let full =
                                std::mem::replace(&mut batch, Vec::with_capacity(BATCH_ROWS));
                            bytes = 0;
                            if tx.send(Ok(full)).is_err() {
                                // The iterator was dropped.
                                return Ok(());
                            }
                        }
                    }
                    if !batch.is_empty() {
                        let _ = tx.send(Ok(batch));
                    }
                    Ok(())
                };
                if let Err(err) = run() {
                    let _ = tx.send(Err(err));
                }
            })
            .map_err(|source| BagError::Io {
                path: self.path.clone(),
                source,
            })?;
        Ok(SqliteMessages {
            rx,
            batch: Vec::new().into_iter(),
        })
    }
}

/// Streaming iterator over one `.db3` file's messages: (topic id, time, data).
pub(crate) struct SqliteMessages {
    rx: Receiver<BagResult<Vec<Row>>>,
    batch: std::vec::IntoIter<Row>,
}

impl Iterator for SqliteMessages {
    type Item = BagResult<Row>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(row) = self.batch.next() {
                return Some(Ok(row));
            }
            match self.rx.recv().ok()? {
                Ok(batch) => self.batch = batch.into_iter(),
                Err(e) => return Some(Err(e)),
            }
        }
    }
}
