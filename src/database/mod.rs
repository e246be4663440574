//! Motion databases: a TOML description of primitives (which files, how to cut them) and the
//! prepared, time-aligned functional data built from it (cached on disk).
//!
//! ```toml
//! name = "bandai-walk"
//!
//! [[primitive]]
//! name = "walk_leftStance"
//! files = ["../../shared/mocap/bandai-namco/dataset-2/data/dataset-2_walk_*.bvh"]
//! rule = "steps"      # whole | segments | steps
//! side = "left"
//! ```
//!
//! Paths are relative to the TOML file.

mod build;
mod cache;
mod config;
mod folder;
mod folder_scan;
mod npz;
mod segments;
mod sources;

pub use build::{ClipInfo, PreparedDatabase, Primitive, StepInfo, build_database, build_primitive};
pub use cache::{CacheOutcome, CacheWriteError, FORMAT_VERSION, default_cache_dir, load_or_build};
pub use config::{BasisSetting, DatabaseConfig, PrimitiveConfig, ReferenceChoice, Rule};
pub use folder::{FolderDatabase, FolderReport, build_folder};
pub use folder_scan::{
    FolderParams, FolderScan, SkeletonGroup, UnplacedFile, bvh_files, scan_files,
};
pub use npz::write_npz;
pub use segments::{Segment, read_annotations, read_segments_csv};
pub use sources::load_source_take;

use std::path::PathBuf;

pub use crate::progress::{NoProgress, Progress};

/// Why a database cannot be built.
#[derive(Debug, thiserror::Error)]
pub enum DatabaseError {
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {message}", path.display())]
    Config { path: PathBuf, message: String },
    #[error(transparent)]
    Bvh(#[from] crate::bvh::BvhError),
    #[error("{}: {message}", path.display())]
    Motion { path: PathBuf, message: String },
    #[error("{}:{line}: {message}", path.display())]
    Segments {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("primitive `{primitive}`: {message}")]
    Primitive { primitive: String, message: String },
    #[error("primitive `{primitive}`: {} has a different skeleton than {}: {reason}", file.display(), first.display())]
    MixedSkeletons {
        primitive: String,
        first: PathBuf,
        file: PathBuf,
        reason: String,
    },
    #[error("primitive `{primitive}`: {message}")]
    NoClips { primitive: String, message: String },
    #[error("{}: no primitive found a clip", path.display())]
    Empty { path: PathBuf },
    #[error("no primitive named `{0}` in the database")]
    UnknownPrimitive(String),
    #[error("cancelled")]
    Cancelled,
}

impl DatabaseError {
    fn primitive(name: &str, message: impl Into<String>) -> DatabaseError {
        DatabaseError::Primitive {
            primitive: name.to_string(),
            message: message.into(),
        }
    }
}
