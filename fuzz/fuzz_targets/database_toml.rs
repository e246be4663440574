//! Any text as a database description (see `motion_atlas::fuzzing::check_database_toml`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| motion_atlas::fuzzing::check_database_toml(data));
