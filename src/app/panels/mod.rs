//! The explorer's panels: each draws from a read-only [`AppState`](super::AppState) and pushes
//! [`Command`](super::state::Command)s, which the app applies after every panel has drawn.
//! Only the playback bar changes its own part (the playhead) directly.

pub mod curves;
pub mod data;
pub mod gallery;
pub mod latent;
pub mod log;
pub mod model;
pub mod playback;
pub mod research;
pub mod sampling;
pub mod walk;
