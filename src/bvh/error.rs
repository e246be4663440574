//! Typed errors of the BVH reader. Every parse error carries a 1-based line and column.

use std::fmt;
use std::path::PathBuf;

/// What went wrong, without the position.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ParseErrorKind {
    #[error("the file is empty")]
    Empty,
    #[error("expected {expected}, found end of file")]
    UnexpectedEof { expected: String },
    #[error("expected {expected}, found `{found}`")]
    UnexpectedToken { expected: String, found: String },
    #[error("`{text}` is not a number ({expected})")]
    InvalidNumber { text: String, expected: String },
    #[error("`{text}` is not a finite number ({expected})")]
    NonFinite { text: String, expected: String },
    #[error(
        "unknown channel `{name}` (expected Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation)"
    )]
    UnknownChannel { name: String },
    #[error("CHANNELS declares {declared} channels but lists {found}")]
    ChannelCountMismatch { declared: usize, found: usize },
    #[error("a `{{` was opened here but never closed")]
    UnclosedBrace,
    #[error("`}}` without a matching `{{`")]
    UnmatchedCloseBrace,
    #[error("no MOTION section (expected `MOTION` after the hierarchy)")]
    MissingMotion,
    #[error("no ROOT in the hierarchy")]
    NoRoot,
    #[error("joint `{name}` has no name")]
    MissingName { name: String },
    #[error(
        "joint name `{name}` contains a brace (a name is the rest of its line, up to one `{{`)"
    )]
    BraceInName { name: String },
    #[error("frame line has {found} values, expected {expected} (one per declared channel)")]
    WrongValueCount { expected: usize, found: usize },
    #[error(
        "file ends after {found} frame lines, but `Frames:` declares {declared} (truncated file?)"
    )]
    TooFewFrames { declared: usize, found: usize },
    #[error("more frame lines than the {declared} declared by `Frames:`")]
    TooManyFrames { declared: usize },
    #[error("the hierarchy nests deeper than {limit} levels")]
    TooDeep { limit: usize },
}

/// A parse error at a position in the source.
#[derive(Clone, Debug, PartialEq)]
pub struct ParseError {
    /// 1-based line.
    pub line: usize,
    /// 1-based column, in bytes.
    pub column: usize,
    pub kind: ParseErrorKind,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "line {}, column {}: {}",
            self.line, self.column, self.kind
        )
    }
}

impl std::error::Error for ParseError {}

/// An error reading a BVH file from disk.
#[derive(Debug, thiserror::Error)]
pub enum BvhError {
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}:{}:{}: {}", path.display(), error.line, error.column, error.kind)]
    Parse { path: PathBuf, error: ParseError },
}

impl BvhError {
    /// The parse error, if this is one.
    pub fn parse_error(&self) -> Option<&ParseError> {
        match self {
            BvhError::Parse { error, .. } => Some(error),
            BvhError::Io { .. } => None,
        }
    }
}
