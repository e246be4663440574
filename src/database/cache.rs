//! The on-disk cache of a prepared database: a versioned, checksummed binary file, written
//! atomically, reused while the description and every source file are unchanged.
//!
//! Layout: `b"MADB"`, format version (u32 LE), CRC-32 of the payload (u32 LE), fingerprint of
//! the inputs (u64 LE), then the postcard-encoded [`PreparedDatabase`].

use std::path::{Path, PathBuf};

use xxhash_rust::xxh3::Xxh3;

use super::build::{PreparedDatabase, build_database};
use super::config::DatabaseConfig;
use super::{DatabaseError, Progress};

const MAGIC: &[u8; 4] = b"MADB";
/// Bumped whenever the prepared data or the way it is computed changes.
pub const FORMAT_VERSION: u32 = 6;

/// Whether the cache was used.
#[derive(Clone, Debug)]
pub enum CacheOutcome {
    /// Loaded from this file.
    Hit(PathBuf),
    /// Built, and written to this file.
    Built(PathBuf),
    /// Built; the cache could not be written (why).
    BuiltNotCached(std::sync::Arc<CacheWriteError>),
    /// Built without looking at the cache.
    Disabled,
}

/// `$MOTION_ATLAS_CACHE`, else `$XDG_CACHE_HOME/motion-atlas`, else `~/.cache/motion-atlas`.
pub fn default_cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("MOTION_ATLAS_CACHE") {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_CACHE_HOME") {
        return PathBuf::from(d).join("motion-atlas");
    }
    match std::env::var_os("HOME") {
        Some(h) => PathBuf::from(h).join(".cache/motion-atlas"),
        None => PathBuf::from(".motion-atlas-cache"),
    }
}

/// The cache keys' hash: XXH3-64 with its default seed, a fixed specification (the same key
/// across runs, platforms and versions of the program). Variable-length fields are preceded by
/// their length, so that two different lists of fields never feed the same bytes.
fn field(hash: &mut Xxh3, bytes: &[u8]) {
    hash.update(&(bytes.len() as u64).to_le_bytes());
    hash.update(bytes);
}

/// Hash of everything the prepared data depends on: the format version, the description text
/// and the path, size and modification time of every source file.
fn fingerprint(config: &DatabaseConfig) -> Result<u64, DatabaseError> {
    let mut h = Xxh3::new();
    h.update(&FORMAT_VERSION.to_le_bytes());
    field(&mut h, config.text.as_bytes());
    let files = config.source_files()?;
    for f in files {
        let meta = std::fs::metadata(&f).map_err(|source| DatabaseError::Io {
            path: f.clone(),
            source,
        })?;
        field(&mut h, f.to_string_lossy().as_bytes());
        h.update(&meta.len().to_le_bytes());
        if let Ok(m) = meta.modified()
            && let Ok(d) = m.duration_since(std::time::UNIX_EPOCH)
        {
            h.update(&d.as_nanos().to_le_bytes());
        }
    }
    Ok(h.digest())
}

/// The cache file of a description: named after the database and a hash of its absolute path.
fn cache_file(config: &DatabaseConfig, dir: &Path) -> PathBuf {
    let abs = std::fs::canonicalize(&config.path).unwrap_or_else(|_| config.path.clone());
    let mut h = Xxh3::new();
    field(&mut h, abs.to_string_lossy().as_bytes());
    let h = h.digest();
    let name: String = config
        .display_name()
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    dir.join(format!("{name}-{h:016x}.madb"))
}

/// Encodes a prepared database with header and checksum.
pub fn encode(db: &PreparedDatabase, fingerprint: u64) -> Result<Vec<u8>, postcard::Error> {
    let payload = postcard::to_stdvec(db)?;
    let mut out = Vec::with_capacity(payload.len() + 20);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    out.extend_from_slice(&fingerprint.to_le_bytes());
    out.extend_from_slice(&payload);
    Ok(out)
}

/// Why a cache file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum CacheError {
    #[error("not a Motion Atlas database cache")]
    NotACache,
    #[error("cache format {found}, this build reads {}", FORMAT_VERSION)]
    Version { found: u32 },
    #[error("checksum mismatch (corrupted cache)")]
    Checksum,
    #[error("cannot decode: {0}")]
    Decode(#[from] postcard::Error),
}

/// Why a built database could not be written to the cache (the database is still used).
#[derive(Debug, thiserror::Error)]
pub enum CacheWriteError {
    #[error("cannot encode: {0}")]
    Encode(#[from] postcard::Error),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Decodes a cache file; `Err` says why it cannot be used.
pub fn decode(bytes: &[u8]) -> Result<(u64, PreparedDatabase), CacheError> {
    if bytes.len() < 20 || &bytes[..4] != MAGIC {
        return Err(CacheError::NotACache);
    }
    let version = u32::from_le_bytes(bytes[4..8].try_into().expect("4 bytes"));
    if version != FORMAT_VERSION {
        return Err(CacheError::Version { found: version });
    }
    let crc = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    let fingerprint = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
    let payload = &bytes[20..];
    if crc32fast::hash(payload) != crc {
        return Err(CacheError::Checksum);
    }
    let db = postcard::from_bytes(payload)?;
    Ok((fingerprint, db))
}

/// Loads the prepared database from the cache when its inputs are unchanged, else builds it
/// and writes the cache (atomically). `cache_dir = None` disables the cache.
pub fn load_or_build(
    config: &DatabaseConfig,
    cache_dir: Option<&Path>,
    progress: &dyn Progress,
) -> Result<(PreparedDatabase, CacheOutcome), DatabaseError> {
    let Some(dir) = cache_dir else {
        return Ok((build_database(config, progress)?, CacheOutcome::Disabled));
    };
    let print = fingerprint(config)?;
    let file = cache_file(config, dir);
    if let Ok(bytes) = std::fs::read(&file)
        && let Ok((stored, db)) = decode(&bytes)
        && stored == print
    {
        return Ok((db, CacheOutcome::Hit(file)));
    }
    let db = build_database(config, progress)?;
    let outcome = match write_cache(&db, print, dir, &file) {
        Ok(()) => CacheOutcome::Built(file),
        Err(e) => CacheOutcome::BuiltNotCached(std::sync::Arc::new(e)),
    };
    Ok((db, outcome))
}

fn write_cache(
    db: &PreparedDatabase,
    print: u64,
    dir: &Path,
    file: &Path,
) -> Result<(), CacheWriteError> {
    let bytes = encode(db, print)?;
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| CacheWriteError::Io { path, source }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    crate::fsio::write_atomic(file, &bytes).map_err(io(file))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_the_specified_xxh3() {
        // XXH3-64 of the empty input, from the specification: a key depends on its input
        // only, not on the build, the platform or the run.
        assert_eq!(Xxh3::new().digest(), 0x2d06_8005_38d3_94c2);
        let key = |text: &[u8]| {
            let mut h = Xxh3::new();
            field(&mut h, text);
            h.digest()
        };
        assert_eq!(key(b"walk"), key(b"walk"));
        assert_ne!(key(b"walk"), key(b"walks"));
    }
}
