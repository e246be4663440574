//! What the explorer's actions and background jobs fail with: the library's own errors, kept
//! typed up to the panel or log line that shows them (the message is their `Display`), and the
//! few the explorer adds (a cancel, a busy slot, a request it cannot meet).
//!
//! ```
//! use motion_atlas::app::AppError;
//! let e = AppError::refused("no .bvh files to open").within("open");
//! assert_eq!(e.to_string(), "open: no .bvh files to open");
//! ```

use std::path::PathBuf;

use crate::analysis::{LatentError, QualityError};
use crate::database::DatabaseError;
use crate::motion::retarget::{CharacterError, RetargetError};
use crate::reduce::ReduceError;
use crate::stats::{ModelFileError, SceneError, StatsError, WalkError};

/// An error of the explorer.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// The user cancelled the job.
    #[error("cancelled")]
    Cancelled,
    /// The user cancelled the job after part of its work.
    #[error("cancelled after {done} of {total} {what}")]
    CancelledAfter {
        done: usize,
        total: usize,
        what: &'static str,
    },
    /// A bug in a job's work; the explorer goes on.
    #[error("internal error (the job panicked)")]
    Panicked,
    /// A file job is running and only one runs at a time.
    #[error("another file operation is running; wait for it or cancel it")]
    Busy,
    /// A request the explorer cannot carry out, said in words.
    #[error("{0}")]
    Refused(String),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: cannot write the description: {source}", path.display())]
    Toml {
        path: PathBuf,
        #[source]
        source: toml::ser::Error,
    },
    #[error("cannot write the demo data: {0}")]
    Demo(#[source] std::io::Error),
    #[error("cannot open the window: {0}")]
    Window(String),
    #[error(transparent)]
    Database(#[from] DatabaseError),
    #[error(transparent)]
    ModelFile(#[from] ModelFileError),
    #[error(transparent)]
    Stats(#[from] StatsError),
    #[error(transparent)]
    Reduce(#[from] ReduceError),
    #[error(transparent)]
    Latent(#[from] LatentError),
    #[error(transparent)]
    Quality(#[from] QualityError),
    #[error(transparent)]
    Walk(#[from] WalkError),
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Character(#[from] CharacterError),
    #[error(transparent)]
    Retarget(#[from] RetargetError),
    #[error(transparent)]
    Export(#[from] crate::export::ExportError),
    /// An error with what it happened in (a job's name, a primitive, a file).
    #[error("{context}: {source}")]
    Within {
        context: String,
        #[source]
        source: Box<AppError>,
    },
}

impl AppError {
    /// A request that cannot be met.
    pub fn refused(message: impl Into<String>) -> AppError {
        AppError::Refused(message.into())
    }

    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> AppError {
        AppError::Io {
            path: path.into(),
            source,
        }
    }

    /// This error, said to have happened in `context`.
    pub fn within(self, context: impl Into<String>) -> AppError {
        AppError::Within {
            context: context.into(),
            source: Box::new(self),
        }
    }
}

/// A request that cannot be met, said in words (`option.ok_or("build a model first")?`).
impl From<&'static str> for AppError {
    fn from(message: &'static str) -> AppError {
        AppError::Refused(message.to_string())
    }
}

/// The explorer's results.
pub type AppResult<T> = Result<T, AppError>;
