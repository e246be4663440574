//! glTF 2.0 assets read whole (`.glb`, or `.gltf` with external or embedded buffers) through
//! the `gltf` crate, so that an animator's character can be retargeted onto and written back
//! with its meshes, materials, textures and skin as they were.
//!
//! The document is kept as JSON ([`serde_json::Value`]) so that every extension and extra
//! survives a round trip; its buffers are merged into one binary buffer and its images
//! embedded, so that the asset can always be written as one self-contained `.glb`.
//!
//! ```no_run
//! use motion_atlas::gltf_asset::GltfAsset;
//! let asset = GltfAsset::read("character.glb".as_ref()).unwrap();
//! let rig = asset.skin_rig().unwrap();
//! println!("{} joints, {} mesh vertices", rig.nodes.len(), asset.mesh_vertices());
//! ```

mod mesh;
mod skin;

use std::path::Path;

use base64::Engine;
use serde_json::{Value, json};

pub use mesh::SkinnedMesh;
pub use skin::{RigNode, Similarity, SkinRig};

/// A glTF asset: its JSON document and its one binary buffer.
#[derive(Clone, Debug)]
pub struct GltfAsset {
    /// The file it was read from (for messages).
    pub path: String,
    /// The document, with one buffer (index 0, no `uri`) and every image in a buffer view.
    pub json: Value,
    /// The binary buffer all buffer views point into.
    pub bin: Vec<u8>,
    /// The document checked and typed by the `gltf` crate (the same content as `json`).
    document: gltf::Document,
}

impl PartialEq for GltfAsset {
    fn eq(&self, other: &GltfAsset) -> bool {
        self.path == other.path && self.json == other.json && self.bin == other.bin
    }
}

/// Why a glTF file cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum GltfReadError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: not a valid glTF 2.0 file: {source}")]
    Parse {
        path: String,
        #[source]
        source: gltf::Error,
    },
    #[error("{path}: not a valid glTF 2.0 file: {source}")]
    Json {
        path: String,
        #[source]
        source: serde_json::Error,
    },
    #[error("{path}: {what} `{uri}` cannot be read ({source}); it is looked for beside the file")]
    MissingFile {
        path: String,
        what: &'static str,
        uri: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {what}: {detail}")]
    Content {
        path: String,
        what: String,
        detail: String,
    },
    #[error(
        "{path}: the file has no skin (no skeleton bound to a mesh); export the character with its \
         armature (Blender: File → Export → glTF 2.0, with Skinning on)"
    )]
    NoSkin { path: String },
    #[error("{path}: the skin `{skin}`: {detail}")]
    Skin {
        path: String,
        skin: String,
        detail: String,
    },
}

impl GltfAsset {
    /// Reads a `.glb` or `.gltf` file; buffers and images named by a relative URI are read
    /// from beside it.
    pub fn read(path: &Path) -> Result<GltfAsset, GltfReadError> {
        let shown = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| GltfReadError::Io {
            path: shown.clone(),
            source,
        })?;
        GltfAsset::from_bytes(&bytes, path.parent(), shown)
    }

    /// Reads an asset from its bytes; `dir` is where relative URIs point (`None`: none may).
    pub fn from_bytes(
        bytes: &[u8],
        dir: Option<&Path>,
        path: String,
    ) -> Result<GltfAsset, GltfReadError> {
        let parse = |source| GltfReadError::Parse {
            path: path.clone(),
            source,
        };
        if bytes.starts_with(b"glTF") && bytes.len() >= 12 {
            let declared = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
            if declared > bytes.len() {
                return Err(GltfReadError::Content {
                    path,
                    what: "the GLB container".into(),
                    detail: format!(
                        "its header declares {declared} bytes, the file has {} (it is truncated)",
                        bytes.len()
                    ),
                });
            }
        }
        // The crate reads the container here and checks the document (indices, types) once
        // its buffers are merged.
        let (json_bytes, blob) = if bytes.starts_with(b"glTF") {
            let glb = gltf::binary::Glb::from_slice(bytes).map_err(parse)?;
            (glb.json.into_owned(), glb.bin.map(|b| b.into_owned()))
        } else {
            (bytes.to_vec(), None)
        };
        let mut json: Value =
            serde_json::from_slice(&json_bytes).map_err(|source| GltfReadError::Json {
                path: path.clone(),
                source,
            })?;
        let mut files = Files {
            dir,
            path: &path,
            blob,
        };
        let bin = merge_buffers(&mut json, &mut files)?;
        let root: gltf::json::Root =
            serde_json::from_value(json.clone()).map_err(|source| GltfReadError::Json {
                path: path.clone(),
                source,
            })?;
        let document = gltf::Document::from_json(root).map_err(parse)?;
        Ok(GltfAsset {
            path,
            json,
            bin,
            document,
        })
    }

    /// The typed document.
    pub fn document(&self) -> &gltf::Document {
        &self.document
    }

    /// The number of vertices of every mesh primitive (its `POSITION` accessor's count).
    pub fn mesh_vertices(&self) -> usize {
        self.document
            .meshes()
            .flat_map(|m| m.primitives())
            .filter_map(|p| p.get(&gltf::Semantic::Positions))
            .map(|a| a.count())
            .sum()
    }

    /// True when the asset has at least one mesh.
    pub fn has_meshes(&self) -> bool {
        self.document.meshes().len() > 0
    }

    fn content(&self, what: impl Into<String>, detail: impl Into<String>) -> GltfReadError {
        GltfReadError::Content {
            path: self.path.clone(),
            what: what.into(),
            detail: detail.into(),
        }
    }
}

/// Where a document's buffers and images come from.
struct Files<'a> {
    dir: Option<&'a Path>,
    path: &'a str,
    /// A GLB's binary chunk.
    blob: Option<Vec<u8>>,
}

impl Files<'_> {
    /// The bytes behind a URI: a `data:` URI decoded, else a file beside the asset.
    fn read_uri(&self, uri: &str, what: &'static str) -> Result<Vec<u8>, GltfReadError> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let data = rest
                .split_once(";base64,")
                .map(|(_, d)| d)
                .ok_or_else(|| self.content(what, "a data URI that is not base64"))?;
            return base64::engine::general_purpose::STANDARD
                .decode(data)
                .map_err(|e| self.content(what, format!("its base64 data: {e}")));
        }
        let missing = |source| GltfReadError::MissingFile {
            path: self.path.to_string(),
            what,
            uri: uri.to_string(),
            source,
        };
        let Some(dir) = self.dir else {
            return Err(missing(std::io::Error::from(std::io::ErrorKind::NotFound)));
        };
        // A relative URI's reserved characters are percent-encoded (`my%20skin.png`).
        let decoded = percent_encoding::percent_decode_str(uri).decode_utf8_lossy();
        std::fs::read(dir.join(decoded.as_ref())).map_err(missing)
    }

    fn content(&self, what: &str, detail: impl Into<String>) -> GltfReadError {
        GltfReadError::Content {
            path: self.path.to_string(),
            what: what.to_string(),
            detail: detail.into(),
        }
    }
}

/// Merges every buffer into one (index 0, no URI), rewriting the buffer views, and embeds every
/// image given by URI as a buffer view; returns the merged binary buffer.
fn merge_buffers(json: &mut Value, files: &mut Files) -> Result<Vec<u8>, GltfReadError> {
    let buffers = json
        .get("buffers")
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    let mut bin = Vec::new();
    let mut starts = Vec::with_capacity(buffers.len());
    for (i, buffer) in buffers.iter().enumerate() {
        let length = buffer["byteLength"].as_u64().unwrap_or(0) as usize;
        let data = match buffer.get("uri").and_then(Value::as_str) {
            Some(uri) => files.read_uri(uri, "buffer")?,
            None if i == 0 => files.blob.take().ok_or_else(|| {
                files.content("buffer 0", "it has no URI and the file has no binary chunk")
            })?,
            None => return Err(files.content(&format!("buffer {i}"), "it has no URI")),
        };
        if data.len() < length {
            return Err(files.content(
                &format!("buffer {i}"),
                format!(
                    "{} bytes where {length} are declared (the file is truncated)",
                    data.len()
                ),
            ));
        }
        pad4(&mut bin);
        starts.push(bin.len());
        bin.extend_from_slice(&data[..length]);
    }
    if let Some(views) = json.get_mut("bufferViews").and_then(Value::as_array_mut) {
        for view in views {
            let b = view["buffer"].as_u64().unwrap_or(0) as usize;
            let offset = view.get("byteOffset").and_then(Value::as_u64).unwrap_or(0);
            let start = *starts.get(b).ok_or_else(|| {
                files.content(
                    "a buffer view",
                    format!("it names buffer {b}, which is missing"),
                )
            })?;
            view["buffer"] = json!(0);
            view["byteOffset"] = json!(start as u64 + offset);
        }
    }
    let images = json
        .get("images")
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    for (i, image) in images.iter().enumerate() {
        let Some(uri) = image.get("uri").and_then(Value::as_str) else {
            continue;
        };
        let mime = image_mime(uri);
        let data = files.read_uri(uri, "image")?;
        pad4(&mut bin);
        let view = push(
            json,
            "bufferViews",
            json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": data.len()}),
        );
        bin.extend_from_slice(&data);
        let image = &mut json["images"][i];
        if let Some(o) = image.as_object_mut() {
            o.remove("uri");
            o.insert("bufferView".into(), json!(view));
            if let Some(m) = mime {
                o.entry("mimeType").or_insert(json!(m));
            }
        }
    }
    pad4(&mut bin);
    if !bin.is_empty() || !buffers.is_empty() {
        json["buffers"] = json!([{"byteLength": bin.len()}]);
    }
    Ok(bin)
}

/// The MIME type of an image URI (`data:image/png;…`, `skin.jpg`).
fn image_mime(uri: &str) -> Option<&'static str> {
    let lower = uri.to_ascii_lowercase();
    if lower.starts_with("data:image/png") || lower.ends_with(".png") {
        Some("image/png")
    } else if lower.starts_with("data:image/jpeg")
        || lower.ends_with(".jpg")
        || lower.ends_with(".jpeg")
    {
        Some("image/jpeg")
    } else {
        None
    }
}

/// Appends `item` to the array `key` of `json` (created when missing); returns its index.
pub fn push(json: &mut Value, key: &str, item: Value) -> usize {
    let array = json
        .as_object_mut()
        .map(|o| o.entry(key).or_insert_with(|| json!([])))
        .and_then(Value::as_array_mut);
    match array {
        Some(a) => {
            a.push(item);
            a.len() - 1
        }
        None => 0,
    }
}

/// Pads a binary buffer with zeros to a multiple of four bytes.
pub fn pad4(bin: &mut Vec<u8>) {
    bin.resize(bin.len().div_ceil(4) * 4, 0);
}

/// A GLB container from its JSON document and binary buffer (both padded as the format asks:
/// the JSON with spaces, the binary with zeros).
pub fn glb_container(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let mut text = json.to_vec();
    text.resize(text.len().div_ceil(4) * 4, b' ');
    let mut bin = bin.to_vec();
    pad4(&mut bin);
    let chunks = 8 + text.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let mut out = Vec::with_capacity(12 + chunks);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&((12 + chunks) as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
    }
    out
}
