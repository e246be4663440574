//! The explorer's panels: each reads [`AppState`](super::AppState) and calls its actions.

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
