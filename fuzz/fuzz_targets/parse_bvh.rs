//! Any byte sequence as a BVH file (see `motion_atlas::fuzzing::check_bvh`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| motion_atlas::fuzzing::check_bvh(data));
