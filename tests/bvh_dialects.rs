//! The reader's tolerance: BOM, CRLF / CR-only / LF mixed, keyword case, names with spaces and
//! colons, scientific notation, `Frames:<TAB>n`, leading-dot numbers, a childless joint without
//! End Site, trailing spaces, blank lines between frames.

use motion_atlas::bvh::{Bvh, Channel, FrameCountPolicy, NodeKind, ParseErrorKind, ParseOptions};
use motion_atlas::motion::Take;

fn dialects() -> Vec<u8> {
    std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/good/dialects.bvh"
    ))
    .unwrap()
}

#[test]
fn mixed_dialects_parse() {
    let bvh = Bvh::parse(&dialects()).unwrap();
    let names: Vec<&str> = bvh.nodes.iter().map(|n| n.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "My Hips: main",
            "Left Leg:1",
            "childless toe",
            "Arm",
            "Arm End"
        ]
    );
    assert_eq!(bvh.nodes[2].kind, NodeKind::Joint);
    assert_eq!(bvh.nodes[4].kind, NodeKind::EndSite);
    assert_eq!(bvh.nodes[1].offset, [15.0, -0.2, 0.0]);
    assert_eq!(bvh.nodes[0].channels[0], Channel::Xposition);
    assert_eq!(bvh.num_channels, 18);
    assert_eq!(bvh.num_frames(), 3);
    assert!((bvh.frame_time - 0.0083333).abs() < 1e-15);
    assert_eq!(bvh.frame(1)[0], 1.5);
    assert_eq!(bvh.frame(2)[13], 11.0);
    // Arm has varying translation channels; they are kept, not dropped.
    let take = Take::from_bvh(&bvh).unwrap();
    assert_eq!(take.varying_joint_names(), ["Arm"]);
    let p0 = take.positions(0);
    let p1 = take.positions(1);
    assert!((p1[0] - p0[0]).x > 0.49);
}

#[test]
fn frame_count_policy() {
    let text = String::from_utf8(dialects())
        .unwrap()
        .replace("Frames:\t3", "Frames: 5");
    let err = Bvh::parse(text.as_bytes()).unwrap_err();
    assert!(matches!(
        err.kind,
        ParseErrorKind::TooFewFrames {
            declared: 5,
            found: 3
        }
    ));
    let lenient = ParseOptions {
        frame_count: FrameCountPolicy::TrustLines,
        ..Default::default()
    };
    assert_eq!(
        Bvh::parse_with(text.as_bytes(), &lenient)
            .unwrap()
            .num_frames(),
        3
    );
}

#[test]
fn several_roots_parse_but_take_says_why_not() {
    let root = |name: &str| {
        format!("ROOT {name}\n{{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n}}\n")
    };
    let text = format!(
        "HIERARCHY\n{}{}MOTION\nFrames: 1\nFrame Time: 0.1\n1 2 3 4 5 6\n",
        root("A"),
        root("B")
    );
    let bvh = Bvh::parse(text.as_bytes()).unwrap();
    assert_eq!(
        bvh.nodes
            .iter()
            .filter(|n| n.kind == NodeKind::Root)
            .count(),
        2
    );
    let err = Take::from_bvh(&bvh).unwrap_err();
    assert!(err.to_string().contains("2 ROOTs"), "{err}");
}
