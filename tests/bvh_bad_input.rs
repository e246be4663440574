//! Every malformed file in `tests/data/bad/` fails with its expected error kind and line,
//! and random corruption of valid files never panics.

use std::path::PathBuf;

use motion_atlas::bvh::{Bvh, ParseErrorKind};
use motion_atlas::motion::Take;

fn kind_name(kind: &ParseErrorKind) -> String {
    let debug = format!("{kind:?}");
    debug
        .split(|c: char| !c.is_alphanumeric())
        .next()
        .unwrap_or_default()
        .to_string()
}

#[test]
fn each_bad_file_gives_its_error_kind_and_line() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/bad");
    let table = std::fs::read_to_string(dir.join("expected.tsv")).unwrap();
    let mut checked = 0;
    for row in table.lines().skip(1) {
        let cols: Vec<&str> = row.split('\t').collect();
        let (file, kind, line) = (cols[0], cols[1], cols[2].parse::<usize>().unwrap());
        let err = Bvh::from_path(dir.join(file)).expect_err(file);
        let message = err.to_string();
        let parse = err.parse_error().expect("a parse error, not an I/O error");
        assert_eq!(kind_name(&parse.kind), kind, "{file}: {message}");
        assert_eq!(parse.line, line, "{file}: {message}");
        assert!(parse.column >= 1);
        assert!(
            message.contains(file),
            "the message names the file: {message}"
        );
        checked += 1;
    }
    assert!(checked >= 30, "only {checked} malformed files");
}

/// A tiny deterministic generator (xorshift64*), so the test needs no extra crate.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

#[test]
fn corrupted_files_never_panic() {
    let base = std::fs::read(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/bad/../good/dialects.bvh"),
    )
    .unwrap();
    let alphabet = b" \t\r\n{}:.-+eE0123456789ROOTJOINTEndSiteOFFSETCHANNELSMOTIONFramesTime";
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut ok = 0;
    for _ in 0..20_000 {
        let mut bytes = base.clone();
        for _ in 0..1 + rng.below(4) {
            let at = rng.below(bytes.len());
            match rng.below(4) {
                0 => bytes[at] = alphabet[rng.below(alphabet.len())],
                1 => {
                    bytes.remove(at);
                }
                2 => bytes.insert(at, alphabet[rng.below(alphabet.len())]),
                _ => bytes.truncate(at),
            }
            if bytes.is_empty() {
                break;
            }
        }
        if let Ok(bvh) = Bvh::parse(&bytes) {
            ok += 1;
            // Whatever parses must also convert and evaluate without panicking.
            if let Ok(take) = Take::from_bvh(&bvh) {
                for f in 0..take.num_frames() {
                    let p = take.positions(f);
                    assert!(p.iter().all(|v| v.is_finite()));
                }
            }
        }
    }
    assert!(ok > 0, "some mutations should still parse");
}
