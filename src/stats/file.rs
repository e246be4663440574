//! Motion model files: `b"MAMM"`, format version (u32 LE), payload length (u64 LE), CRC-32 of
//! the payload (u32 LE), then the postcard-encoded [`MotionModel`]. Written atomically; a
//! truncated, corrupted or future-version file is a clear error. `.json` export for reading by
//! other tools.

use std::path::{Path, PathBuf};

use super::model::MotionModel;

const MAGIC: &[u8; 4] = b"MAMM";
/// Bumped whenever the model layout changes.
pub const MODEL_FORMAT_VERSION: u32 = 8;
/// The model file extension.
pub const MODEL_EXTENSION: &str = "mamodel";
const HEADER: usize = 20;

/// Why a model file cannot be read or written.
#[derive(Debug, thiserror::Error)]
pub enum ModelFileError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: not a Motion Atlas model file (expected the `MAMM` header)", path.display())]
    NotAModel { path: PathBuf },
    #[error(
        "{}: model format {found}, this build reads format {MODEL_FORMAT_VERSION}{}",
        path.display(),
        if *found > MODEL_FORMAT_VERSION { " (written by a newer Motion Atlas)" } else { " (rebuild the model)" }
    )]
    Version { path: PathBuf, found: u32 },
    #[error("{}: truncated: {expected} bytes of model expected, {found} present", path.display())]
    Truncated {
        path: PathBuf,
        expected: u64,
        found: u64,
    },
    #[error("{}: checksum mismatch: the file is corrupted", path.display())]
    Checksum { path: PathBuf },
    #[error("{}: cannot decode the model: {source}", path.display())]
    Decode {
        path: PathBuf,
        source: postcard::Error,
    },
    #[error("{}: cannot encode the model: {source}", path.display())]
    Encode {
        path: PathBuf,
        source: postcard::Error,
    },
    #[error("{}: cannot write the model as JSON: {source}", path.display())]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("{}: invalid model: {source}", path.display())]
    Invalid {
        path: PathBuf,
        source: crate::stats::InvalidModel,
    },
}

/// The model as bytes (header + payload).
pub fn encode_model(model: &MotionModel) -> Result<Vec<u8>, postcard::Error> {
    let payload = postcard::to_stdvec(model)?;
    let mut out = Vec::with_capacity(HEADER + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&MODEL_FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    Ok(out)
}

/// Reads a model from bytes; `path` names it in errors.
pub fn decode_model(bytes: &[u8], path: &Path) -> Result<MotionModel, ModelFileError> {
    let path = path.to_path_buf();
    if bytes.len() < 4 || &bytes[..4] != MAGIC {
        return Err(ModelFileError::NotAModel { path });
    }
    if bytes.len() < HEADER {
        return Err(ModelFileError::Truncated {
            path,
            expected: HEADER as u64,
            found: bytes.len() as u64,
        });
    }
    let word = |a: usize| u32::from_le_bytes(bytes[a..a + 4].try_into().expect("4 bytes"));
    let found = word(4);
    if found != MODEL_FORMAT_VERSION {
        return Err(ModelFileError::Version { path, found });
    }
    let length = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes"));
    let payload = &bytes[HEADER..];
    if payload.len() as u64 != length {
        return Err(ModelFileError::Truncated {
            path,
            expected: length,
            found: payload.len() as u64,
        });
    }
    if crc32fast::hash(payload) != word(16) {
        return Err(ModelFileError::Checksum { path });
    }
    let mut model: MotionModel =
        postcard::from_bytes(payload).map_err(|source| ModelFileError::Decode {
            path: path.clone(),
            source,
        })?;
    model
        .validate()
        .map_err(|source| ModelFileError::Invalid { path, source })?;
    Ok(model)
}

/// Writes a model file atomically; returns its size in bytes.
pub fn save_model(model: &MotionModel, path: &Path) -> Result<usize, ModelFileError> {
    let bytes = encode_model(model).map_err(|source| ModelFileError::Encode {
        path: path.to_path_buf(),
        source,
    })?;
    crate::fsio::write_atomic(path, &bytes).map_err(|source| ModelFileError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(bytes.len())
}

/// Reads a model file.
pub fn load_model(path: &Path) -> Result<MotionModel, ModelFileError> {
    let bytes = std::fs::read(path).map_err(|source| ModelFileError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    decode_model(&bytes, path)
}

/// Writes the model as pretty JSON (atomically).
pub fn export_model_json(model: &MotionModel, path: &Path) -> Result<(), ModelFileError> {
    let text = serde_json::to_string_pretty(model).map_err(|source| ModelFileError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    crate::fsio::write_atomic(path, text.as_bytes()).map_err(|source| ModelFileError::Io {
        path: path.to_path_buf(),
        source,
    })
}
