//! The `sample` command and the mixture benches: bad files and arguments, closed pipes, and
//! refits per count of k-means++ clusterings.

use super::*;

#[test]
fn sample_command_rejects_bad_model_files_and_arguments() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&std::ffi::OsStr]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
            .arg("sample")
            .args(args)
            .output()
            .unwrap();
        assert!(!out.status.success());
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(!stderr.contains("panicked"), "{stderr}");
        stderr
    };
    let out = dir.path().as_os_str();
    let missing = dir.path().join("missing.mamodel");
    let e = run(&[missing.as_os_str(), "--out".as_ref(), out]);
    assert!(e.contains("missing.mamodel"), "{e}");
    let junk = dir.path().join("junk.mamodel");
    std::fs::write(&junk, b"MAMM\x01\x00\x00\x00short").unwrap();
    let e = run(&[junk.as_os_str(), "--out".as_ref(), out]);
    assert!(e.contains("junk.mamodel") && e.contains("truncated"), "{e}");
    let Some((_, model)) = walk_model(Method::Fpca, 3) else {
        return;
    };
    let good = dir.path().join("walk.mamodel");
    save_model(&model, &good).unwrap();
    let e = run(&[
        good.as_os_str(),
        "--out".as_ref(),
        out,
        "--latent".as_ref(),
        "1,x".as_ref(),
    ]);
    assert!(
        e.contains("--latent") && e.contains("comma-separated numbers"),
        "{e}"
    );
    let e = run(&[
        good.as_os_str(),
        "--out".as_ref(),
        out,
        "--component".as_ref(),
        "99".as_ref(),
    ]);
    assert!(e.contains("--component 99"), "{e}");
    let e = run(&[
        good.as_os_str(),
        "--out".as_ref(),
        out,
        "--constrain".as_ref(),
        "Nose@last=1,2,3".as_ref(),
    ]);
    assert!(e.contains("no joint `Nose`"), "{e}");
    // Conflicting, ignored or out-of-range options are errors.
    let with = |extra: &[&str]| {
        let mut args: Vec<&std::ffi::OsStr> = vec![good.as_os_str(), "--out".as_ref(), out];
        args.extend(extra.iter().map(std::ffi::OsStr::new));
        run(&args)
    };
    let e = with(&["--n", "5", "--latent", "0.5"]);
    assert!(e.contains("--n must be 1"), "{e}");
    let e = with(&["--component", "0", "--constrain", "Hips@last=0,90,40"]);
    assert!(
        e.contains("does not apply to --latent or --constrain"),
        "{e}"
    );
    let e = with(&["--n", "0"]);
    assert!(e.contains("--n must be between 1 and"), "{e}");
    let e = with(&["--constrain", "Hips@400=0,90,40"]);
    assert!(e.contains("frame 400 is past the longest clip"), "{e}");
}

/// One BVH file of the demo database, written into `dir`.
fn demo_bvh(dir: &Path) -> PathBuf {
    let toml = motion_atlas::demo::write_demo_database(dir).unwrap();
    motion_atlas::fsio::find_bvh_files(toml.parent().unwrap())
        .into_iter()
        .next()
        .unwrap()
}

#[test]
fn a_closed_pipe_ends_the_cli_quietly() {
    use std::io::BufRead as _;
    let dir = tempfile::tempdir().unwrap();
    let bvh = demo_bvh(dir.path());
    // `positions` prints thousands of lines; the reader takes one and closes the pipe.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .arg("positions")
        .arg(&bvh)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert_eq!(first.trim(), "frame,joint,x,y,z");
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{:?}: {stderr}", out.status);
    assert!(stderr.is_empty(), "{stderr}");
}

#[test]
fn a_closed_pipe_ends_println_output_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let bvh = demo_bvh(dir.path());
    // `segment` prints with println!. The read end is closed before it has loaded the file, so
    // its first line meets a closed pipe.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .arg("segment")
        .arg(&bvh)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(out.status.success(), "{:?}: {stderr}", out.status);
}

/// `bench sample --kmeans-starts 10,1` refits the held-out model's mixture once per count: with
/// 10 (the default search's) it is the model's own mixture, to the printed digit.
#[test]
fn bench_sample_refits_the_mixture_per_count_of_kmeans_starts() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["bench", "sample", "assets/bandai-walk.toml", "--n", "10"])
        .args(["--kmeans-starts", "10,1"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let held: Vec<&str> = stdout
        .lines()
        .filter(|l| l.starts_with("held-out"))
        .collect();
    assert_eq!(held.len(), 3, "{stdout}");
    let figures = |line: &str| {
        line.split_once(": ")
            .unwrap()
            .1
            .split(", mixture")
            .next()
            .unwrap()
            .to_string()
    };
    assert!(
        held[1].starts_with("held-out (10 k-means start(s)): "),
        "{}",
        held[1]
    );
    assert!(
        held[2].starts_with("held-out (1 k-means start(s)): "),
        "{}",
        held[2]
    );
    assert_eq!(figures(held[0]), figures(held[1]), "{stdout}");
    assert!(held[1].contains(", mixture search ") && !held[0].contains("mixture search"));
}

/// `--kmeans-starts 0` is refused with the value and what was expected, before reading the
/// database, by `bench sample` and `bench bounded-fits`.
#[test]
fn benches_refuse_zero_kmeans_starts() {
    for bench in [
        &["sample", "no-such-db.toml"][..],
        &[
            "bounded-fits",
            "no-such-db.toml",
            "--primitive",
            "walk",
            "--mixture-only",
        ][..],
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
            .arg("bench")
            .args(bench)
            .args(["--kmeans-starts", "10,0"])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success()
                && stderr.contains(
                    "--kmeans-starts 0: expected counts of k-means++ clusterings of at least 1"
                )
                && !stderr.contains("panicked"),
            "{bench:?}: {stderr}"
        );
    }
}
