//! The user guide and the docs hold together: every relative link in `README.md` and `docs/`
//! resolves, every screenshot they name exists, and the README stays a guide (short, no dated
//! lines).

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `README.md`, `docs/*.md` and `screenshots/README.md`.
fn documents() -> Vec<PathBuf> {
    let mut out = vec![
        root().join("README.md"),
        root().join("screenshots/README.md"),
    ];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .expect("a docs/ folder")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    assert!(
        ["method.md", "results.md", "architecture.md", "cli.md"]
            .iter()
            .all(|name| docs.iter().any(|d| d.ends_with(name))),
        "{docs:?}"
    );
    out.extend(docs);
    out
}

/// The targets of the markdown links and images `](target)` in `text`.
fn link_targets(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(at) = rest.find("](") {
        rest = &rest[at + 2..];
        if let Some(end) = rest.find(')') {
            out.push(rest[..end].trim().to_string());
        }
    }
    out
}

#[test]
fn every_relative_link_resolves() {
    let mut checked = 0;
    for doc in documents() {
        let text = std::fs::read_to_string(&doc).unwrap();
        let dir = doc.parent().unwrap();
        for target in link_targets(&text) {
            if target.starts_with("http://") || target.starts_with("https://") {
                continue;
            }
            let path = target.split('#').next().unwrap();
            if path.is_empty() {
                continue;
            }
            assert!(
                dir.join(path).exists(),
                "{}: the link `{target}` points nowhere",
                doc.display()
            );
            checked += 1;
        }
    }
    assert!(checked >= 20, "only {checked} links found");
}

/// Every `screenshots/NAME.png` the documents name, linked or in text.
fn named_screenshots(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (at, _) in text.match_indices(".png") {
        let start = text[..at]
            .rfind(|c: char| !(c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '/'))
            .map_or(0, |i| i + 1);
        out.push(text[start..at + 4].to_string());
    }
    out
}

#[test]
fn every_screenshot_named_exists() {
    let mut named = 0;
    for doc in documents() {
        let text = std::fs::read_to_string(&doc).unwrap();
        for name in named_screenshots(&text) {
            let file = Path::new(&name).file_name().unwrap().to_owned();
            // Figures the commands write (`--plot OUT.png`) are not screenshots.
            if !name.contains("screenshots/") && !doc.ends_with("screenshots/README.md") {
                continue;
            }
            assert!(
                root().join("screenshots").join(&file).exists(),
                "{}: names `{name}`, which is not in screenshots/",
                doc.display()
            );
            named += 1;
        }
    }
    assert!(named >= 9, "only {named} screenshots named");
}

#[test]
fn the_readme_is_a_short_guide_without_dates() {
    let text = std::fs::read_to_string(root().join("README.md")).unwrap();
    let lines = text.lines().count();
    assert!(lines <= 400, "README.md has {lines} lines");
    for (i, line) in text.lines().enumerate() {
        let dated = line.as_bytes().windows(10).any(|w| {
            w.iter().enumerate().all(|(j, &c)| match j {
                4 | 7 => c == b'-',
                _ => c.is_ascii_digit(),
            }) && w.starts_with(b"20")
        });
        assert!(!dated, "README.md line {}: a dated line: {line}", i + 1);
    }
    // The two commands are the contract with a new user.
    assert!(text.contains("cargo run --release") && text.contains("cargo test"));
}

/// The `bench …` invocations the documents quote (inline code starting `bench ` or
/// `motion-atlas bench `), as argument lists with whether some were elided: `…` and `[…]` dropped, the placeholders `DB`, `P`
/// and `MODELS` given a value; `bench WHAT` and `bench …` (the family, not an invocation) left
/// out.
fn bench_invocations(text: &str) -> Vec<(Vec<String>, bool)> {
    let mut out = Vec::new();
    for span in text.split('`').skip(1).step_by(2) {
        let span = span.strip_prefix("motion-atlas ").unwrap_or(span);
        if !span.starts_with("bench ") || span.contains("WHAT") || span.contains('|') {
            continue;
        }
        let args: Vec<String> = span
            .split_whitespace()
            .filter(|t| !t.contains('…') && !t.starts_with('['))
            .map(|t| match t {
                "DB" | "P" | "MODELS" => "x".to_string(),
                other => other.to_string(),
            })
            .collect();
        if args.len() > 1 {
            // `bench sfpca-robustness` alone names the command rather than running it.
            let partial = span.contains('…') || args.len() == 2;
            out.push((args, partial));
        }
    }
    out
}

/// Every `bench` invocation the documents quote parses with today's flags (a renamed or
/// removed flag fails here instead of in a reader's shell); one with elided arguments may lack
/// a required one, nothing else.
#[test]
fn every_documented_bench_invocation_parses() {
    use clap::Parser;
    let mut checked = 0;
    for doc in documents() {
        let text = std::fs::read_to_string(&doc).unwrap();
        for (args, elided) in bench_invocations(&text) {
            let argv = std::iter::once("motion-atlas".to_string()).chain(args.iter().cloned());
            match motion_atlas::cli::Cli::try_parse_from(argv) {
                Ok(_) => {}
                // `bench bounded-fits … --sfpca-only` leaves the database out on purpose.
                Err(e) if elided && e.kind() == clap::error::ErrorKind::MissingRequiredArgument => {
                }
                Err(e) => panic!(
                    "{}: `{}` does not parse:\n{e}",
                    doc.display(),
                    args.join(" ")
                ),
            }
            checked += 1;
        }
    }
    eprintln!("{checked} documented bench invocations parse");
    assert!(checked >= 10, "{checked}");
}
