//! The BVH (Biovision Hierarchy) file format: a streaming reader, a writer, and the raw data
//! model they share.
//!
//! This layer knows the *file*: nodes, offsets, channel lists and the channel values of each
//! frame, exactly as written. It knows nothing about quaternions or units; that is the job of
//! [`crate::motion`].
//!
//! ```
//! use motion_atlas::bvh::Bvh;
//! let text = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n End Site\n {\n  OFFSET 0 10 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.033333\n1 2 3 0 0 90\n";
//! let bvh = Bvh::parse(text.as_bytes()).unwrap();
//! assert_eq!(bvh.num_frames(), 1);
//! assert_eq!(bvh.frame(0), &[1.0, 2.0, 3.0, 0.0, 0.0, 90.0]);
//! ```

mod cursor;
mod error;
mod parse;
mod write;

pub use error::{BvhError, ParseError, ParseErrorKind};
pub use parse::{FrameCountPolicy, ParseOptions};
pub use write::write_bvh;

use std::path::Path;

/// One of the six BVH channel kinds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Channel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

impl Channel {
    /// Parses a channel name, ignoring ASCII case (`Xrotation`, `XROTATION`, `xRotation`).
    pub fn from_name(name: &str) -> Option<Channel> {
        const ALL: [(&str, Channel); 6] = [
            ("xposition", Channel::Xposition),
            ("yposition", Channel::Yposition),
            ("zposition", Channel::Zposition),
            ("xrotation", Channel::Xrotation),
            ("yrotation", Channel::Yrotation),
            ("zrotation", Channel::Zrotation),
        ];
        ALL.iter()
            .find(|(n, _)| n.eq_ignore_ascii_case(name))
            .map(|&(_, c)| c)
    }

    /// The canonical spelling used when writing.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Xposition => "Xposition",
            Channel::Yposition => "Yposition",
            Channel::Zposition => "Zposition",
            Channel::Xrotation => "Xrotation",
            Channel::Yrotation => "Yrotation",
            Channel::Zrotation => "Zrotation",
        }
    }

    /// The axis index (0 = X, 1 = Y, 2 = Z).
    pub fn axis(self) -> usize {
        match self {
            Channel::Xposition | Channel::Xrotation => 0,
            Channel::Yposition | Channel::Yrotation => 1,
            Channel::Zposition | Channel::Zrotation => 2,
        }
    }

    pub fn is_rotation(self) -> bool {
        matches!(
            self,
            Channel::Xrotation | Channel::Yrotation | Channel::Zrotation
        )
    }
}

/// What a hierarchy node is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum NodeKind {
    Root,
    Joint,
    /// An `End Site`: an offset without channels, the tip of a chain.
    EndSite,
}

/// One node of the hierarchy, in file order (a parent always precedes its children).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BvhNode {
    /// The name as written (may contain spaces or colons). End Sites get `"<parent> End"`.
    pub name: String,
    pub kind: NodeKind,
    /// Index of the parent node; `None` for a ROOT.
    pub parent: Option<usize>,
    pub offset: [f64; 3],
    pub channels: Vec<Channel>,
    /// Index of this node's first channel within a frame's values.
    pub first_channel: usize,
    /// 1-based line of the node's keyword in the source file (0 when built in memory).
    pub line: usize,
}

/// A parsed BVH file: the hierarchy and the raw channel values of every frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Bvh {
    pub nodes: Vec<BvhNode>,
    /// Seconds per frame, as written after `Frame Time:`.
    pub frame_time: f64,
    /// Number of values per frame (sum of all nodes' channel counts).
    pub num_channels: usize,
    /// Number of frames.
    pub frames: usize,
    /// Frame-major channel values: `values[f * num_channels + c]`.
    pub values: Vec<f64>,
}

impl Bvh {
    /// Parses BVH text with the default (strict) options.
    pub fn parse(bytes: &[u8]) -> Result<Bvh, ParseError> {
        parse::parse(bytes, &ParseOptions::default())
    }

    /// Parses BVH text with explicit options.
    pub fn parse_with(bytes: &[u8], options: &ParseOptions) -> Result<Bvh, ParseError> {
        parse::parse(bytes, options)
    }

    /// Reads and parses a file; errors name the file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Bvh, BvhError> {
        Self::from_path_with(path, &ParseOptions::default())
    }

    /// Reads and parses a file with explicit options.
    pub fn from_path_with(path: impl AsRef<Path>, options: &ParseOptions) -> Result<Bvh, BvhError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| BvhError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        parse::parse(&bytes, options).map_err(|error| BvhError::Parse {
            path: path.to_path_buf(),
            error,
        })
    }

    /// The `Frame Time:` of a file, read from its header only (the hierarchy and the two motion
    /// header lines), without parsing the motion; `None` when the file cannot be read or has
    /// no valid frame time (the full parse then says why).
    pub fn frame_time_in_header(path: impl AsRef<Path>) -> Option<f64> {
        use std::io::BufRead;
        let file = std::fs::File::open(path).ok()?;
        for line in std::io::BufReader::new(file).lines() {
            let line = line.ok()?;
            let t = line.trim();
            if let Some(v) = t
                .strip_prefix("Frame Time:")
                .or_else(|| t.strip_prefix("Frame time:"))
            {
                return v
                    .trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite() && *v > 0.0);
            }
        }
        None
    }

    pub fn num_frames(&self) -> usize {
        self.frames
    }

    /// The channel values of frame `f`.
    pub fn frame(&self, f: usize) -> &[f64] {
        &self.values[f * self.num_channels..(f + 1) * self.num_channels]
    }

    /// Frames per second (0 when the frame time is 0).
    pub fn fps(&self) -> f64 {
        if self.frame_time > 0.0 {
            1.0 / self.frame_time
        } else {
            0.0
        }
    }

    /// Serializes to BVH text (see [`write_bvh`]).
    pub fn to_bvh_string(&self) -> String {
        let mut out = Vec::new();
        write_bvh(self, &mut out).expect("writing to a Vec cannot fail");
        String::from_utf8(out).expect("the writer emits UTF-8")
    }
}
