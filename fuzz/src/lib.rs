//! The bag reader, included by path for the fuzz targets, and their shared helpers.
#[path = "../../src/bag/mod.rs"]
pub mod bag;

/// Writes `data` to a per-process scratch file (in /dev/shm when it exists) and reads it as
/// a bag completely: info, every message, every decode. Errors are fine; panics and huge
/// allocations are what the fuzzer looks for.
pub fn read_bag_bytes(data: &[u8], ext: &str) {
    use std::sync::OnceLock;
    static PATH: OnceLock<std::path::PathBuf> = OnceLock::new();
    let path = PATH.get_or_init(|| {
        let dir = if std::path::Path::new("/dev/shm").is_dir() {
            std::path::PathBuf::from("/dev/shm")
        } else {
            std::env::temp_dir()
        };
        dir.join(format!("palpate-fuzz-{}.{ext}", std::process::id()))
    });
    if std::fs::write(path, data).is_err() {
        return;
    }
    let Ok(b) = bag::open(path) else { return };
    let _ = b.info();
    let Ok(messages) = b.messages(None) else {
        return;
    };
    for m in messages {
        match m {
            Ok(m) => {
                if let Ok(v) = b.decode(&m) {
                    let _ = bag::flatten(&v);
                }
            }
            Err(_) => break,
        }
    }
}
