//! Decompresses a ROS 1 bag's bz2 chunks ahead of the reader, on worker threads.
//!
//! bz2 is slow to decompress (about 10 MB/s of output per core here against lz4's GB/s),
//! and a bag's chunks are independent: once the reader meets its first bz2 chunk, the
//! chunks after it that the index lists (and the reader wants) are handed round-robin to
//! [`workers`] threads, each with its own file handle. Chunk `k` of that list goes to worker
//! `k % n`, and each worker's results wait in a channel of one, so taking them round the
//! workers gives them in file order, with at most two chunks per worker decompressed
//! ahead (memory stays bounded by a few chunks, each at most
//! [`MAX_CHUNK_BYTES`](super::MAX_CHUNK_BYTES)).
//!
//! The workers only ever produce a chunk exactly as the reader would have: the same
//! record header checks ([`chunk_header`](super::chunk_header)), the same
//! [`decompress`](super::decompress) with its declared-size cap. On anything else (a
//! worker's error, a chunk at a position the reader does not reach next) the prefetch ends
//! and the reader goes on alone, reading and decompressing the chunk itself, so damage is
//! reported by the one code path that reports it without prefetching, at the same place
//! and in the same words.
use std::collections::VecDeque;
use std::path::Path;
use std::sync::mpsc::{sync_channel, Receiver};

use super::{chunk_header, decompress, Fields, FileCursor, OP_CHUNK};

/// Most worker threads (the reader itself is one more).
const MAX_WORKERS: usize = 4;

/// Worker threads for this machine: its cores, at least 1, at most [`MAX_WORKERS`].
pub(super) fn workers() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().clamp(1, MAX_WORKERS))
}

/// A chunk as a worker left it: its position and decompressed bytes, or `None` when the
/// worker could not produce it (then it stops).
type Fetched = (u64, Option<Vec<u8>>);

/// Chunks being decompressed ahead of the reader.
pub(super) struct Prefetch {
    /// Positions of the chunks not yet taken, in file order.
    positions: VecDeque<u64>,
    /// One result channel per worker.
    results: Vec<Receiver<Fetched>>,
    /// Worker of the next chunk.
    next: usize,
}

impl Prefetch {
    /// Starts `workers` threads on the chunks at `positions` (file order) of the bag at
    /// `path`.
    pub(super) fn start(path: &Path, positions: Vec<u64>, workers: usize) -> Self {
        let workers = workers.clamp(1, positions.len().max(1));
        let mut results = Vec::with_capacity(workers);
        for k in 0..workers {
            let (tx, rx) = sync_channel::<Fetched>(1);
            let mine: Vec<u64> = positions.iter().copied().skip(k).step_by(workers).collect();
            let path = path.to_path_buf();
            // Detached: a worker stops at its last chunk, at its first failure, or when
            // the reader drops its channel (the send fails).
            std::thread::spawn(move || {
                let Ok(mut file) = FileCursor::open(&path) else {
                    let _ = tx.send((mine.first().copied().unwrap_or(0), None));
                    return;
                };
                let (mut header, mut raw) = (Vec::new(), Vec::new());
                for pos in mine {
                    let chunk = fetch(&mut file, pos, &mut header, &mut raw);
                    let failed = chunk.is_none();
                    if tx.send((pos, chunk)).is_err() || failed {
                        return;
                    }
                }
            });
            results.push(rx);
        }
        Prefetch {
            positions: positions.into(),
            results,
            next: 0,
        }
    }

    /// The decompressed chunk at `pos` of `size` bytes, when it is the next one prefetched
    /// and its worker produced it; `None` otherwise, and then this prefetch has ended (the
    /// caller drops it and reads the chunk itself).
    pub(super) fn take(&mut self, pos: u64, size: u64) -> Option<Vec<u8>> {
        if self.positions.front() != Some(&pos) {
            return None;
        }
        self.positions.pop_front();
        let worker = self.next % self.results.len();
        self.next += 1;
        match self.results[worker].recv() {
            Ok((at, Some(data))) if at == pos && data.len() as u64 == size => Some(data),
            _ => None,
        }
    }
}

/// Reads and decompresses the chunk record at `pos` as the reader does, or `None` on any
/// problem (the reader then meets it itself).
fn fetch(f: &mut FileCursor, pos: u64, header: &mut Vec<u8>, raw: &mut Vec<u8>) -> Option<Vec<u8>> {
    f.seek(pos).ok()?;
    let (_, dlen) = f.record_header(header).ok()?;
    let fields = Fields::parse(header).ok()?;
    if fields.op().ok()? != OP_CHUNK {
        return None;
    }
    let (compression, size) = chunk_header(&fields, dlen).ok()?;
    f.read_into(dlen, raw, "chunk data").ok()?;
    if compression == "none" {
        return Some(std::mem::take(raw));
    }
    let mut out = Vec::new();
    decompress(&compression, raw, size, &mut out).ok()?;
    Some(out)
}

#[cfg(test)]
mod tests {
    use std::io::Write;

    use super::super::tests::field;
    use super::*;

    /// A file of chunk records (bz2, one "none", one with damaged data); returns the
    /// file, each chunk's position, declared size and content.
    fn chunk_file() -> (tempfile::NamedTempFile, Vec<(u64, u64, Vec<u8>)>) {
        let mut file = tempfile::NamedTempFile::new().unwrap();
        let mut bytes = b"padding".to_vec();
        let mut chunks = Vec::new();
        for k in 0..7u8 {
            let content: Vec<u8> = (0..5000u32)
                .map(|i| (i as u8).wrapping_mul(k + 1))
                .collect();
            let (compression, data) = if k == 3 {
                ("none", content.clone())
            } else {
                let mut bz = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::fast());
                bz.write_all(&content).unwrap();
                let mut data = bz.finish().unwrap();
                if k == 5 {
                    let mid = data.len() / 2;
                    data[mid] ^= 0xff;
                }
                ("bz2", data)
            };
            let mut header = field("op", &[OP_CHUNK]);
            header.extend(field("compression", compression.as_bytes()));
            header.extend(field("size", &(content.len() as u32).to_le_bytes()));
            chunks.push((bytes.len() as u64, content.len() as u64, content));
            bytes.extend((header.len() as u32).to_le_bytes());
            bytes.extend(&header);
            bytes.extend((data.len() as u32).to_le_bytes());
            bytes.extend(&data);
        }
        file.write_all(&bytes).unwrap();
        (file, chunks)
    }

    #[test]
    fn chunks_come_back_in_order_until_the_damaged_one() {
        let (file, chunks) = chunk_file();
        for workers in [1, 2, 3, 8] {
            let positions = chunks.iter().map(|c| c.0).collect();
            let mut p = Prefetch::start(file.path(), positions, workers);
            for (k, (pos, size, content)) in chunks.iter().enumerate() {
                let got = p.take(*pos, *size);
                if k == 5 {
                    // Damaged: no chunk, the reader reads it itself (and reports it).
                    assert_eq!(got, None, "{workers} workers");
                    break;
                }
                assert_eq!(got.as_ref(), Some(content), "chunk {k}, {workers} workers");
            }
        }
    }

    #[test]
    fn a_chunk_out_of_turn_or_of_another_size_ends_the_prefetch() {
        let (file, chunks) = chunk_file();
        let positions: Vec<u64> = chunks.iter().map(|c| c.0).collect();
        let mut p = Prefetch::start(file.path(), positions.clone(), 2);
        assert_eq!(p.take(chunks[1].0, chunks[1].1), None);
        let mut p = Prefetch::start(file.path(), positions, 2);
        assert_eq!(p.take(chunks[0].0, chunks[0].1 + 1), None);
        // A position that is not a chunk record.
        let mut p = Prefetch::start(file.path(), vec![3], 2);
        assert_eq!(p.take(3, 10), None);
    }
}
