//! The properties the fuzz targets check (`fuzz/fuzz_targets/*`), kept here so that
//! `cargo test` replays the saved corpora and crash files through the very same code
//! (`tests/fuzz_corpus.rs`).
//!
//! Each check takes arbitrary bytes and panics only when a property is broken; typed errors
//! on bad input are the expected outcome.
//!
//! ```
//! // Garbage is a typed error, not a panic.
//! motion_atlas::fuzzing::check_bvh(b"HIERARCHY\nROOT {");
//! motion_atlas::fuzzing::check_model_payload(&[0xff; 16]);
//! motion_atlas::fuzzing::check_database_toml(b"[[primitive]]\nname = 3");
//! ```

use std::path::Path;

use rand::SeedableRng as _;

use crate::bvh::Bvh;
use crate::database::DatabaseConfig;
use crate::motion::Take;
use crate::stats::{decode_model, take_bvh_bytes};

/// The fuzz targets, by the name of their folder under `fuzz/regressions/`.
pub const TARGETS: [&str; 3] = ["parse_bvh", "decode_model", "database_toml"];

/// Runs the check of one target (by name) on one input; `false` for an unknown target.
pub fn check(target: &str, data: &[u8]) -> bool {
    match target {
        "parse_bvh" => check_bvh(data),
        "decode_model" => check_model_payload(data),
        "database_toml" => check_database_toml(data),
        _ => return false,
    }
    true
}

/// Any bytes: the reader returns a value or a typed error; whatever parses also converts to a
/// take, evaluates forward kinematics and round-trips through the writer.
pub fn check_bvh(data: &[u8]) {
    let Ok(bvh) = Bvh::parse(data) else { return };
    let again = Bvh::parse(bvh.to_bvh_string().as_bytes()).expect("written BVH must parse");
    assert_eq!(again.values, bvh.values, "values changed in a round trip");
    if let Ok(take) = Take::from_bvh(&bvh) {
        for f in 0..take.num_frames().min(4) {
            let _ = take.positions(f);
        }
    }
}

/// Any model payload, wrapped in a valid header with its CRC recomputed (so the fuzzer
/// reaches the decoder and the validation, not only the checksum): decoding is a typed error
/// or a model that samples a clip whose BVH is finite, or is refused as non-finite.
pub fn check_model_payload(payload: &[u8]) {
    let mut file = Vec::with_capacity(payload.len() + 20);
    file.extend_from_slice(b"MAMM");
    file.extend_from_slice(&crate::stats::MODEL_FORMAT_VERSION.to_le_bytes());
    file.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    file.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
    file.extend_from_slice(payload);
    let Ok(model) = decode_model(&file, Path::new("fuzz.mamodel")) else {
        return;
    };
    let seed = payload
        .iter()
        .fold(0u64, |h, &b| h.rotate_left(5) ^ u64::from(b));
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let clip = model.sample(&mut rng, None);
    let take = model.foot_locked_take(&clip);
    match take_bvh_bytes(&take) {
        Ok(bytes) => {
            let text = String::from_utf8(bytes).expect("the writer writes UTF-8");
            assert!(
                !text.contains("NaN") && !text.contains("inf"),
                "a non-finite value reached the BVH text"
            );
        }
        Err(e) => assert_eq!(e.kind(), std::io::ErrorKind::InvalidData, "{e}"),
    }
}

/// Any text as a database description: a typed error, or a description whose TOML round trip
/// parses to the same primitives. File patterns are resolved under a folder that does not
/// exist, so nothing on disk is read.
pub fn check_database_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("/nonexistent-motion-atlas-fuzz/db.toml");
    let Ok(mut config) = DatabaseConfig::from_str(text, path) else {
        return;
    };
    config.base_dir = path.parent().expect("a parent").to_path_buf();
    let written = config.to_toml().expect("a parsed description serializes");
    let again = DatabaseConfig::from_str(&written, path).expect("written TOML must parse");
    assert_eq!(
        again.to_toml().expect("serializes"),
        written,
        "the description changed in a round trip"
    );
    for p in &config.primitives {
        let _ = config.resolve_files(p);
    }
}
