//! ROS 2 bags: the bag directory, its `metadata.yaml`, and the merging of its storage files.
//!
//! A ROS 2 bag is a directory with a `metadata.yaml` (format version, storage plugin, the
//! relative paths of its storage files in order, per-topic counts, start and duration) and
//! one or more storage files, SQLite ([`super::ros2_sqlite`]) or MCAP
//! ([`super::ros2_mcap`]). A directory without `metadata.yaml` is read from the storage
//! files it holds (sorted by name), and a single storage file can be opened alone.
//!
//! Topics are merged across files by name: each file numbers its topics on its own, and a
//! per-file map sends those numbers to the bag's connections. Counts and the time range come
//! from `metadata.yaml` when there is one (so opening a large SQLite bag reads no message),
//! else from the storage files (MCAP summary, or SQL over the messages table). Bags
//! compressed as a whole file or per message (`compression_mode`) are reported as
//! unsupported.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::error::{BagError, BagResult};
use super::ros2_mcap::{McapFile, McapMessages};
use super::ros2_sqlite::{SqliteFile, SqliteMessages};
use super::{Format, RawMessage, Summary};

#[derive(Debug, Deserialize)]
struct MetadataFile {
    rosbag2_bagfile_information: Metadata,
}

#[derive(Debug, Deserialize)]
struct Metadata {
    #[serde(default)]
    version: u32,
    #[serde(default)]
    storage_identifier: String,
    #[serde(default)]
    relative_file_paths: Vec<String>,
    #[serde(default)]
    starting_time: Option<StartingTime>,
    #[serde(default)]
    duration: Option<Nanoseconds>,
    #[serde(default)]
    topics_with_message_count: Vec<TopicWithCount>,
    #[serde(default)]
    compression_mode: Option<String>,
    #[serde(default)]
    compression_format: Option<String>,
}

#[derive(Debug, Deserialize)]
struct StartingTime {
    nanoseconds_since_epoch: i64,
}

#[derive(Debug, Deserialize)]
struct Nanoseconds {
    nanoseconds: i64,
}

#[derive(Debug, Deserialize)]
struct TopicWithCount {
    message_count: u64,
    topic_metadata: TopicMetadata,
}

#[derive(Debug, Deserialize)]
struct TopicMetadata {
    name: String,
}

/// Largest `metadata.yaml` read (bytes).
const MAX_METADATA_BYTES: u64 = 64 << 20;

#[derive(Debug)]
enum Storage {
    Sqlite(SqliteFile),
    Mcap(McapFile),
}

/// A storage file of the bag, with its topic numbers mapped to the bag's connections.
#[derive(Debug)]
struct StorageFile {
    path: PathBuf,
    storage: Storage,
    /// File's topic (or channel) id → bag connection index.
    to_conn: BTreeMap<i64, usize>,
}

/// An open ROS 2 bag.
#[derive(Debug)]
pub(crate) struct Ros2Bag {
    files: Vec<StorageFile>,
}

fn read_metadata(path: &Path) -> BagResult<Metadata> {
    let bad = |detail: String| BagError::Metadata {
        path: path.to_path_buf(),
        detail,
    };
    let len = std::fs::metadata(path)
        .map_err(|source| BagError::Io {
            path: path.to_path_buf(),
            source,
        })?
        .len();
    if len > MAX_METADATA_BYTES {
        return Err(bad(format!(
            "{len} bytes, more than a metadata file can be"
        )));
    }
    let text = std::fs::read_to_string(path).map_err(|source| BagError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let file: MetadataFile = serde_yaml_ng::from_str(&text).map_err(|e| bad(e.to_string()))?;
    Ok(file.rosbag2_bagfile_information)
}

fn kind_of(path: &Path) -> Option<Format> {
    match path.extension()?.to_str()? {
        "db3" => Some(Format::Ros2Sqlite3),
        "mcap" => Some(Format::Ros2Mcap),
        _ => None,
    }
}

impl Ros2Bag {
    /// Opens a bag directory.
    pub(crate) fn open_dir(dir: &Path) -> BagResult<(Self, Format, Summary)> {
        let meta_path = dir.join("metadata.yaml");
        if !meta_path.exists() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
                .map_err(|source| BagError::Io {
                    path: dir.to_path_buf(),
                    source,
                })?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| kind_of(p).is_some())
                .collect();
            files.sort();
            let Some(first) = files.first() else {
                return Err(BagError::NotABag {
                    path: dir.to_path_buf(),
                    detail: "a directory without metadata.yaml, .db3 or .mcap files".to_string(),
                });
            };
            let format = kind_of(first).unwrap_or(Format::Ros2Sqlite3);
            files.retain(|p| kind_of(p) == Some(format));
            return Self::open_files(&files, format, None);
        }
        let meta = read_metadata(&meta_path)?;
        let mode = meta.compression_mode.as_deref().unwrap_or("");
        if !mode.is_empty() && !mode.eq_ignore_ascii_case("none") {
            return Err(BagError::Unsupported {
                path: dir.to_path_buf(),
                detail: format!(
                    "bag compressed per {} with {}",
                    mode.to_lowercase(),
                    meta.compression_format.as_deref().unwrap_or("?")
                ),
            });
        }
        let format = match meta.storage_identifier.as_str() {
            "sqlite3" => Format::Ros2Sqlite3,
            "mcap" => Format::Ros2Mcap,
            other => {
                return Err(BagError::Unsupported {
                    path: meta_path,
                    detail: format!("storage `{other}` (version {})", meta.version),
                })
            }
        };
        if meta.relative_file_paths.is_empty() {
            return Err(BagError::Metadata {
                path: meta_path,
                detail: "no relative_file_paths".to_string(),
            });
        }
        let files: Vec<PathBuf> = meta
            .relative_file_paths
            .iter()
            .map(|p| dir.join(p))
            .collect();
        Self::open_files(&files, format, Some(&meta))
    }

    /// Opens a single storage file.
    pub(crate) fn open_file(path: &Path) -> BagResult<(Self, Format, Summary)> {
        let mut head = [0u8; 8];
        let is_mcap = std::fs::File::open(path)
            .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head))
            .is_ok()
            && head == *super::ros2_mcap::MAGIC;
        let format = if is_mcap {
            Format::Ros2Mcap
        } else {
            Format::Ros2Sqlite3
        };
        Self::open_files(&[path.to_path_buf()], format, None)
    }

    fn open_files(
        paths: &[PathBuf],
        format: Format,
        meta: Option<&Metadata>,
    ) -> BagResult<(Self, Format, Summary)> {
        let need_counts = meta.is_none();
        let mut summary = Summary::default();
        let mut files = Vec::new();
        let mut computed = vec![0u64; 0];
        let mut have_counts = true;
        for path in paths {
            let (storage, fs) = match format {
                Format::Ros2Mcap => {
                    let (f, s) = McapFile::open(path)?;
                    (Storage::Mcap(f), s)
                }
                _ => {
                    let (f, s) = SqliteFile::open(path, need_counts)?;
                    (Storage::Sqlite(f), s)
                }
            };
            let mut to_conn = BTreeMap::new();
            for (id, c) in fs.connections {
                let idx = match summary.connections.iter().position(|k| k.topic == c.topic) {
                    Some(i) => i,
                    None => {
                        summary.connections.push(c);
                        computed.push(0);
                        summary.connections.len() - 1
                    }
                };
                to_conn.insert(id, idx);
            }
            match &fs.counts {
                Some(counts) => {
                    for (id, n) in counts {
                        if let Some(&i) = to_conn.get(id) {
                            computed[i] += n;
                        }
                    }
                }
                None => have_counts = false,
            }
            summary.start_ns = min_opt(summary.start_ns, fs.start_ns);
            summary.end_ns = max_opt(summary.end_ns, fs.end_ns);
            if summary.damage.is_none() {
                summary.damage = fs.damage;
            }
            files.push(StorageFile {
                path: path.clone(),
                storage,
                to_conn,
            });
        }
        summary.counts = computed;
        if let Some(meta) = meta {
            if !have_counts {
                // The storage gave no counts (SQLite, to open without a scan): the metadata's.
                for (c, n) in summary.connections.iter().zip(summary.counts.iter_mut()) {
                    *n = meta
                        .topics_with_message_count
                        .iter()
                        .filter(|t| *t.topic_metadata.name == *c.topic)
                        .map(|t| t.message_count)
                        .sum();
                }
                let total: u64 = summary.counts.iter().sum();
                if let (Some(start), true) = (&meta.starting_time, total > 0) {
                    let start = u64::try_from(start.nanoseconds_since_epoch).unwrap_or(0);
                    let dur = meta
                        .duration
                        .as_ref()
                        .map_or(0, |d| u64::try_from(d.nanoseconds).unwrap_or(0));
                    summary.start_ns = Some(start);
                    summary.end_ns = Some(start.saturating_add(dur));
                } else if total == 0 {
                    summary.start_ns = None;
                    summary.end_ns = None;
                }
            }
        }
        Ok((Ros2Bag { files }, format, summary))
    }

    /// Streams the messages of the wanted connections, file after file.
    pub(crate) fn messages(&self, wanted: Option<Vec<bool>>) -> BagResult<Ros2Messages<'_>> {
        Ok(Ros2Messages {
            bag: self,
            wanted,
            file: 0,
            current: None,
            done: false,
        })
    }
}

fn min_opt(a: Option<u64>, b: Option<u64>) -> Option<u64> {
    match (a, b) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

fn max_opt(a: Option<u64>, b: Option<u64>) -> Option<u64> {
    match (a, b) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    }
}

enum FileMessages {
    Sqlite(SqliteMessages),
    // Boxed: the MCAP scanner's buffers make it far larger than the SQLite cursor.
    Mcap(Box<McapMessages>),
}

/// Streaming iterator over a ROS 2 bag's messages.
pub(crate) struct Ros2Messages<'b> {
    bag: &'b Ros2Bag,
    wanted: Option<Vec<bool>>,
    file: usize,
    current: Option<FileMessages>,
    done: bool,
}

impl Ros2Messages<'_> {
    fn wanted_ids(&self, f: &StorageFile) -> Option<Vec<i64>> {
        let w = self.wanted.as_ref()?;
        Some(
            f.to_conn
                .iter()
                .filter(|(_, &i)| w.get(i).copied().unwrap_or(false))
                .map(|(&id, _)| id)
                .collect(),
        )
    }
}

impl Iterator for Ros2Messages<'_> {
    type Item = BagResult<RawMessage>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if self.done {
                return None;
            }
            let bag = self.bag;
            let Some(file) = bag.files.get(self.file) else {
                self.done = true;
                return None;
            };
            if self.current.is_none() {
                let ids = self.wanted_ids(file);
                if ids.as_ref().is_some_and(|i| i.is_empty()) {
                    self.file += 1;
                    continue;
                }
                let opened = match &file.storage {
                    Storage::Sqlite(s) => s.messages(ids).map(FileMessages::Sqlite),
                    Storage::Mcap(m) => m.messages(ids).map(|m| FileMessages::Mcap(Box::new(m))),
                };
                match opened {
                    Ok(m) => self.current = Some(m),
                    Err(e) => {
                        self.done = true;
                        return Some(Err(e));
                    }
                }
            }
            let next = match self.current.as_mut() {
                Some(FileMessages::Sqlite(m)) => m.next(),
                Some(FileMessages::Mcap(m)) => m.next(),
                None => None,
            };
            match next {
                None => {
                    self.current = None;
                    self.file += 1;
                }
                Some(Err(e)) => {
                    self.done = true;
                    return Some(Err(e));
                }
                Some(Ok((id, time_ns, data))) => {
                    let Some(&conn) = file.to_conn.get(&id) else {
                        self.done = true;
                        return Some(Err(BagError::Corrupt {
                            path: file.path.clone(),
                            offset: 0,
                            detail: format!(
                                "message of topic id {id}, which the file does not declare"
                            ),
                        }));
                    };
                    if self
                        .wanted
                        .as_ref()
                        .is_some_and(|w| !w.get(conn).copied().unwrap_or(false))
                    {
                        continue;
                    }
                    return Some(Ok(RawMessage {
                        conn,
                        time_ns,
                        data,
                    }));
                }
            }
        }
    }
}
