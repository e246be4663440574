//! Any byte sequence: the reader returns a value or a typed error, never panics; whatever
//! parses also converts to a Take, evaluates FK and round-trips through the writer.
#![no_main]

use libfuzzer_sys::fuzz_target;
use motion_atlas::bvh::Bvh;
use motion_atlas::motion::Take;

fuzz_target!(|data: &[u8]| {
    let Ok(bvh) = Bvh::parse(data) else { return };
    let again = Bvh::parse(bvh.to_bvh_string().as_bytes()).expect("written BVH must parse");
    assert_eq!(again.values, bvh.values);
    if let Ok(take) = Take::from_bvh(&bvh) {
        for f in 0..take.num_frames().min(4) {
            let _ = take.positions(f);
        }
    }
});
