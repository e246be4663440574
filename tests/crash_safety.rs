//! A process killed while it writes a model file or a database cache leaves the old file
//! intact, never a torn one.
#![cfg(unix)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn cli() -> Command {
    Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
}

/// Files of `dir` whose name starts with `.` + `stem` and holds `.tmp` (a write in progress).
fn temporaries(dir: &Path, stem: &str) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| {
                    let n = p.file_name().unwrap().to_string_lossy().into_owned();
                    n.starts_with(&format!(".{stem}")) && n.contains(".tmp")
                })
                .collect()
        })
        .unwrap_or_default()
}

/// Runs `cmd` with slowed writes and kills it (SIGKILL) as soon as a temporary of `stem`
/// appears in `dir`. Returns false when the command ended before that.
fn kill_while_writing(mut cmd: Command, dir: &Path, stem: &str) -> bool {
    let mut child = cmd
        .env("MOTION_ATLAS_WRITE_DELAY_MS", "40")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(120) {
        if !temporaries(dir, stem).is_empty() {
            // Let it write a few pieces, then kill it mid-file.
            std::thread::sleep(Duration::from_millis(90));
            child.kill().unwrap();
            child.wait().unwrap();
            return true;
        }
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    panic!("no write of {stem} started within two minutes");
}

#[test]
fn killing_a_writer_leaves_the_old_model_and_cache_intact() {
    let tmp = tempfile::tempdir().unwrap();
    let toml = motion_atlas::demo::write_demo_database(&tmp.path().join("demo")).unwrap();
    let cache = tmp.path().join("cache");
    let models = tmp.path().join("models");
    let build = |dims: &str| {
        let mut c = cli();
        c.args([
            "build",
            "--method",
            "fpca",
            "--primitive",
            "reach_rightHand",
        ])
        .args(["--dims", dims, "--out"])
        .arg(&models)
        .arg("--cache-dir")
        .arg(&cache)
        .arg(&toml);
        c
    };
    // The old files: a model at 3 dims, and the database cache it was built from.
    assert!(build("3").status().unwrap().success());
    let model = models.join("reach_rightHand.mamodel");
    let old_model = std::fs::read(&model).unwrap();
    let cache_file = std::fs::read_dir(&cache)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|e| e == "madb"))
        .expect("a database cache");
    let old_cache = std::fs::read(&cache_file).unwrap();

    // Killed while writing the model at 5 dims: the old model is still there, whole.
    assert!(
        kill_while_writing(build("5"), &models, "reach_rightHand.mamodel"),
        "the build ended before writing"
    );
    assert_eq!(
        std::fs::read(&model).unwrap(),
        old_model,
        "the model file changed"
    );
    motion_atlas::stats::load_model(&model).expect("the old model still loads");

    // A changed source makes build-db rebuild and rewrite the cache: killed while writing it,
    // the old cache is intact.
    let source = motion_atlas::fsio::find_bvh_files(toml.parent().unwrap())[0].clone();
    let text = std::fs::read(&source).unwrap();
    std::fs::write(&source, &text).unwrap();
    let file = std::fs::File::options().append(true).open(&source).unwrap();
    file.set_modified(std::time::SystemTime::now() + Duration::from_secs(5))
        .unwrap();
    let mut c = cli();
    c.arg("build-db").arg("--cache-dir").arg(&cache).arg(&toml);
    let stem = cache_file
        .file_name()
        .unwrap()
        .to_string_lossy()
        .into_owned();
    assert!(
        kill_while_writing(c, &cache, &stem),
        "build-db ended before writing the cache"
    );
    assert_eq!(
        std::fs::read(&cache_file).unwrap(),
        old_cache,
        "the cache file changed"
    );
    // And without interruption, the new cache replaces it and loads.
    let out = cli()
        .arg("build-db")
        .arg("--cache-dir")
        .arg(&cache)
        .arg(&toml)
        .output()
        .unwrap();
    assert!(out.status.success());
    let again = cli()
        .arg("build-db")
        .arg("--cache-dir")
        .arg(&cache)
        .arg(&toml)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&again.stdout);
    assert!(text.contains("loaded from cache"), "{text}");
}
