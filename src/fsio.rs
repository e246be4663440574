//! File-system helpers: atomic writes so that a crash never leaves a half-written file.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Fault injection for the crash-safety tests: with `MOTION_ATLAS_WRITE_DELAY_MS=n`, writes go
/// out in 4 KiB pieces with an `n` ms pause after each, so a test can kill a process while it
/// is writing.
fn write_delay() -> Option<std::time::Duration> {
    let ms: u64 = std::env::var("MOTION_ATLAS_WRITE_DELAY_MS")
        .ok()?
        .parse()
        .ok()?;
    Some(std::time::Duration::from_millis(ms))
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, synced, then
/// renamed over the target. A process killed at any moment leaves the old file (or none),
/// never a torn one; at worst a hidden `.NAME.tmp…` file stays behind.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    // Unique per process and call: two threads writing the same file must not share a
    // temporary (the second rename would find it gone).
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".{name}.tmp{}-{n}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        match write_delay() {
            Some(pause) => {
                for piece in bytes.chunks(4096) {
                    f.write_all(piece)?;
                    f.flush()?;
                    std::thread::sleep(pause);
                }
            }
            None => f.write_all(bytes)?,
        }
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// All `.bvh` files under `dir`, sorted.
pub fn find_bvh_files(dir: &Path) -> Vec<PathBuf> {
    let pattern = format!(
        "{}/**/*.bvh",
        glob::Pattern::escape(&dir.display().to_string())
    );
    let mut files: Vec<PathBuf> = glob::glob(&pattern)
        .map(|paths| paths.filter_map(Result::ok).collect())
        .unwrap_or_default();
    files.sort();
    files
}

#[cfg(test)]
mod tests {
    #[test]
    fn concurrent_atomic_writes_of_one_file_all_succeed() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("same.txt");
        std::thread::scope(|s| {
            for i in 0..8 {
                let path = &path;
                s.spawn(move || {
                    for _ in 0..50 {
                        super::write_atomic(path, format!("writer {i}").as_bytes()).unwrap();
                    }
                });
            }
        });
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("writer "), "{text}");
        // No temporary is left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
