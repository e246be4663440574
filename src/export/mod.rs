//! Writing takes: BVH or binary glTF 2.0 (`.glb`), chosen by the output's extension, always
//! atomically (temp file + rename) and never with non-finite values.
//!
//! ```no_run
//! use motion_atlas::export::{ExportOptions, write_take};
//! # let take: motion_atlas::motion::Take = unimplemented!();
//! write_take(&take, "walk.glb".as_ref(), &ExportOptions::default()).unwrap();
//! ```

mod character_glb;
mod gltf;

use std::path::Path;
use std::sync::Arc;

pub use character_glb::{ANIMATION_NAME, character_glb_bytes};
pub use gltf::{GlbOptions, GltfError, glb_bytes};

use crate::motion::retarget::CharacterBody;
use crate::motion::{RotationOrder, Take};

/// The file formats a take can be written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TakeFormat {
    Bvh,
    Glb,
}

impl TakeFormat {
    /// The format of an output path, from its extension (`.bvh`, `.glb`; any case).
    pub fn of_path(path: &Path) -> Option<TakeFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "bvh" => Some(TakeFormat::Bvh),
            "glb" => Some(TakeFormat::Glb),
            _ => None,
        }
    }
}

/// How a take is written.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ExportOptions {
    pub glb: GlbOptions,
    /// A `.glb` written onto this glTF character's own asset (its meshes and skin) instead of
    /// a skeleton of our own; the take must be on the character's skeleton.
    pub body: Option<Arc<CharacterBody>>,
}

/// Why a take was not written.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{path}: expected a .bvh or .glb output")]
    Extension { path: String },
    #[error("{path}: {source}")]
    Gltf {
        path: String,
        #[source]
        source: GltfError,
    },
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

/// A take as BVH text (ZXY rotations), refused with `InvalidData` when any value is
/// non-finite: nothing non-finite ever reaches a BVH file.
pub fn bvh_bytes(take: &Take) -> std::io::Result<Vec<u8>> {
    let bvh = take.to_bvh(RotationOrder::ZXY);
    let finite = bvh.values.iter().all(|v| v.is_finite())
        && bvh
            .nodes
            .iter()
            .all(|n| n.offset.iter().all(|v| v.is_finite()))
        && bvh.frame_time.is_finite();
    if !finite {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "the motion has non-finite values; nothing was written",
        ));
    }
    let mut bytes = Vec::new();
    crate::bvh::write_bvh(&bvh, &mut bytes)?;
    Ok(bytes)
}

/// Writes a take in the format its path's extension names.
pub fn write_take(take: &Take, path: &Path, options: &ExportOptions) -> Result<(), ExportError> {
    let name = || path.display().to_string();
    let bytes = match TakeFormat::of_path(path) {
        Some(TakeFormat::Bvh) => bvh_bytes(take).map_err(|source| ExportError::Io {
            path: name(),
            source,
        })?,
        Some(TakeFormat::Glb) => match &options.body {
            Some(body) => character_glb_bytes(take, body),
            None => glb_bytes(take, &options.glb),
        }
        .map_err(|source| ExportError::Gltf {
            path: name(),
            source,
        })?,
        None => return Err(ExportError::Extension { path: name() }),
    };
    crate::fsio::write_atomic(path, &bytes).map_err(|source| ExportError::Io {
        path: name(),
        source,
    })
}
