//! Any model payload behind a valid header (see `motion_atlas::fuzzing::check_model_payload`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| motion_atlas::fuzzing::check_model_payload(data));
