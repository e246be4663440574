//! Replays every saved fuzz input (`fuzz/regressions/<target>/`: a minimized corpus of each
//! fuzz target plus every crash it ever found) through the same checks the fuzz targets run
//! (`motion_atlas::fuzzing`), so a stable `cargo test` keeps them fixed.

use std::path::PathBuf;

#[test]
fn saved_fuzz_inputs_replay_without_panics() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions");
    for target in motion_atlas::fuzzing::TARGETS {
        let dir = root.join(target);
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.is_file())
            .collect();
        files.sort();
        assert!(
            files.len() >= 3,
            "{}: only {} saved inputs",
            dir.display(),
            files.len()
        );
        for f in &files {
            let data = std::fs::read(f).unwrap();
            let outcome = std::panic::catch_unwind(|| motion_atlas::fuzzing::check(target, &data));
            match outcome {
                Ok(known) => assert!(known, "unknown fuzz target {target}"),
                Err(_) => panic!("{target}: {} fails its check", f.display()),
            }
        }
        eprintln!("{target}: {} inputs replayed", files.len());
    }
}
