//! Step detection on real takes: alternating stance sides, directions, start and end steps,
//! standing, mirrored takes, a static file root, and the `segment` command.

use super::*;

#[test]
fn bandai_walk_steps_alternate_and_sit_on_slow_feet() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let files = bandai_walks(&shared);
    assert_eq!(files.len(), 23);
    let params = StepParams::default();
    let (mut left, mut right) = (0, 0);
    for path in &files {
        let take = take(path);
        let seg = segment_steps(&take, &params).unwrap();
        let name = path.file_name().unwrap().to_string_lossy();
        assert!(
            seg.steps.len() >= 6,
            "{name}: only {} steps",
            seg.steps.len()
        );
        for s in &seg.steps {
            let secs = (s.end - s.start) as f64 / seg.fps;
            assert!(
                (0.3..=1.2).contains(&secs),
                "{name}: step {s:?} lasts {secs} s"
            );
            match s.side {
                Side::Left => left += 1,
                Side::Right => right += 1,
            }
        }
        for w in seg.steps.windows(2) {
            if w[0].end == w[1].start {
                assert_ne!(w[0].side, w[1].side, "{name}: {:?} then {:?}", w[0], w[1]);
            }
        }
        // Contacts coincide with low foot speed: every contact frame is below the threshold
        // and contact frames are far slower on average than swing frames.
        for (contacts, speeds) in [
            (&seg.left_contacts, &seg.speeds[0]),
            (&seg.right_contacts, &seg.speeds[1]),
        ] {
            let mut inside = vec![false; speeds.len()];
            for &(s, e) in contacts {
                inside[s..e].iter_mut().for_each(|x| *x = true);
            }
            let mean = |want: bool| {
                let v: Vec<f64> = speeds
                    .iter()
                    .zip(&inside)
                    .filter(|(_, i)| **i == want)
                    .map(|(s, _)| *s)
                    .collect();
                v.iter().sum::<f64>() / v.len().max(1) as f64
            };
            assert!(
                speeds
                    .iter()
                    .zip(&inside)
                    .all(|(s, i)| !i || *s < seg.speed_threshold)
            );
            assert!(
                mean(true) < 0.2 * mean(false),
                "{name}: contact {} vs swing {}",
                mean(true),
                mean(false)
            );
        }
        // The stance foot of a step is in contact at its start.
        for s in &seg.steps {
            let contacts = if s.side == Side::Left {
                &seg.left_contacts
            } else {
                &seg.right_contacts
            };
            assert!(
                contacts.iter().any(|&(a, b)| a <= s.start && s.start < b),
                "{name}: {s:?}"
            );
        }
    }
    assert!(left >= 100 && right >= 100, "left {left}, right {right}");
}

#[test]
fn segment_command_prints_the_documented_json() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .args(["segment", "--json"])
        .arg(shared.join("mocap/bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["fps"].as_f64().unwrap().round(), 30.0);
    let steps = v["steps"].as_array().unwrap();
    assert!(steps.len() >= 10);
    for s in steps {
        let side = s["side"].as_str().unwrap();
        assert!(side == "left" || side == "right");
        assert!(s["start"].as_u64().unwrap() < s["end"].as_u64().unwrap());
        let kind = s["kind"].as_str().unwrap();
        assert!(["start", "cycle", "end"].contains(&kind), "{kind}");
    }
    assert!(v["standing"].is_array(), "{}", v["standing"]);
}

/// The take played backwards in time.
fn reversed(take: &Take) -> Take {
    let nj = take.skeleton.num_joints();
    let n = take.num_frames();
    let mut out = take.clone();
    out.root_translation.reverse();
    out.rotations = (0..n)
        .rev()
        .flat_map(|f| take.rotations[f * nj..(f + 1) * nj].to_vec())
        .collect();
    for v in &mut out.varying {
        v.values.reverse();
    }
    out
}

#[test]
fn steps_are_labelled_by_direction_and_a_reversed_walk_walks_backwards() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    use motion_atlas::motion::StepDirection;
    let file = &bandai_walks(&shared)[0];
    let mut forward = take(file);
    if let Some(p) = forward.promote_moving_child_root() {
        forward = p;
    }
    let count = |t: &Take, d: StepDirection| {
        let seg = segment_steps(t, &StepParams::default()).unwrap();
        (
            seg.steps.iter().filter(|s| s.direction == d).count(),
            seg.steps.len(),
        )
    };
    let (ahead, all) = count(&forward, StepDirection::Forward);
    assert!(all >= 4 && ahead == all, "{ahead} of {all} steps forward");
    let (back, all) = count(&reversed(&forward), StepDirection::Backward);
    assert!(
        all >= 4 && back == all,
        "{back} of {all} reversed steps backward"
    );
    // `segment --json` reports the direction of every step.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_motion-atlas"))
        .args(["segment", "--json"])
        .arg(file)
        .output()
        .unwrap();
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let steps = json["steps"].as_array().unwrap();
    assert!(
        !steps.is_empty() && steps.iter().all(|s| s["direction"] == "forward"),
        "{json}"
    );
    // A database keeps the directions it asks for.
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "name = \"d\"\n[[primitive]]\nname = \"back\"\nfiles = [{:?}]\nrule = \"steps\"\nside = \"left\"\ndirections = [\"backward\"]\n",
        file.display().to_string()
    );
    let config = DatabaseConfig::from_path(&write_config(dir.path(), &text)).unwrap();
    let err = build_database(&config, &NoProgress)
        .unwrap_err()
        .to_string();
    assert!(err.contains("no left-stance step"), "{err}");
    // An unknown direction is a clear error naming the file and the value.
    let bad = write_config(dir.path(), &text.replace("backward", "upward"));
    let err = DatabaseConfig::from_path(&bad).unwrap_err().to_string();
    assert!(err.contains("upward") && err.contains(".toml"), "{err}");
}

/// The one shared Bandai walk that begins with both feet planted (frames 0–16) is not at rest:
/// its file root (`joint_Root`) is static, but the hips already move faster than 5 cm/s within
/// the first 0.25 s (a weight shift). The rest rule reads the pelvis, so it finds no standing
/// and no start step there.
#[test]
fn a_static_file_root_does_not_make_a_moving_body_rest() {
    use motion_atlas::motion::StepKind;
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let path = shared.join("mocap/bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh");
    let take = take(&path);
    let seg = segment_steps(&take, &StepParams::default()).unwrap();
    let planted = |c: &[(usize, usize)]| c.first().is_some_and(|&(s, e)| s == 0 && e >= 16);
    assert!(planted(&seg.left_contacts) && planted(&seg.right_contacts));
    let root_still = (1..8).all(|f| take.root_translation[f] == take.root_translation[0]);
    assert!(root_still, "the file root is static");
    let hips = take.skeleton.joint_index("Hips").unwrap();
    let up = take.skeleton.up;
    let (p0, p7) = (take.positions(0)[hips], take.positions(7)[hips]);
    assert!(
        up.on_ground(p7 - p0).length() * seg.fps / 7.0 > 5.0,
        "the hips move"
    );
    assert!(seg.standing.is_empty(), "{:?}", seg.standing);
    assert_eq!(seg.steps[0].kind, StepKind::Cycle);
}

/// A CMU-rig take that starts standing (PFNN's `NewCaptures10_000.bvh`): its first step is a
/// start step from rest to the first heel strike.
#[test]
fn a_walk_from_standing_has_a_start_step_from_rest_to_the_first_strike() {
    use motion_atlas::motion::StepKind;
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let path = shared.join("mocap/pfnn-edinburgh/NewCaptures10_000.bvh");
    let take = take(&path);
    let seg = segment_steps(&take, &StepParams::default()).unwrap();
    // It begins at rest, both feet planted from frame 0 for at least 0.5 s; its hands move
    // there, so that rest is no standing stretch (see the next test).
    let first_contact = |c: &[(usize, usize)]| c.first().filter(|c| c.0 == 0).map(|c| c.1);
    let (s0, s1) = (
        0,
        first_contact(&seg.left_contacts)
            .zip(first_contact(&seg.right_contacts))
            .map(|(l, r)| l.min(r))
            .expect("both feet planted from frame 0"),
    );
    assert!(
        s1 as f64 >= 0.5 * seg.fps,
        "both feet planted for {s1} frames"
    );
    let first = &seg.steps[0];
    assert_eq!(first.kind, StepKind::Start, "{first:?}");
    // It ends at the first heel strike after the rest, of the foot that swung.
    let strike = seg
        .left_contacts
        .iter()
        .chain(&seg.right_contacts)
        .map(|c| c.0)
        .filter(|&s| s >= s1)
        .min()
        .unwrap();
    assert_eq!(first.end, strike);
    let swing = if seg.right_contacts.iter().any(|c| c.0 == strike) {
        Side::Right
    } else {
        Side::Left
    };
    assert_eq!(
        first.side,
        swing.other(),
        "the stance foot is the one that stays planted"
    );
    // It starts at rest: its first 0.25 s inside the standing stretch, both feet planted, the
    // hips' ground speed below 5 cm/s (the rig's units are converted to centimetres).
    let lead = (0.25 * seg.fps).round() as usize;
    assert!(first.start >= s0 && first.start + lead <= s1, "{first:?}");
    let cm = take.skeleton.units.cm_per_unit().unwrap();
    let hips = take.skeleton.joint_index("Hips").unwrap();
    let (a, b) = (
        take.positions(first.start)[hips],
        take.positions(first.start + lead)[hips],
    );
    let speed = take.skeleton.up.on_ground(b - a).length() * cm * seg.fps / lead as f64;
    assert!(speed < 5.0, "{speed} cm/s");
    // The step after it is a cycle step from its end.
    assert_eq!(seg.steps[1].start, first.end);
    assert_eq!(seg.steps[1].kind, StepKind::Cycle);
}

/// The fastest joint's speed (cm/s, over ±0.1 s) on each frame of `range`.
fn fastest_joint_cm_s(
    take: &motion_atlas::motion::Take,
    range: std::ops::Range<usize>,
) -> Vec<f64> {
    let fps = 1.0 / take.frame_time;
    let half = (0.1 * fps).round() as usize;
    let cm = take.skeleton.units.cm_per_unit().unwrap();
    range
        .map(|f| {
            let (a, b) = (
                f.saturating_sub(half),
                (f + half).min(take.num_frames() - 1),
            );
            let (pa, pb) = (take.positions(a), take.positions(b));
            let dt = (b - a) as f64 / fps;
            pa.iter()
                .zip(&pb)
                .map(|(p, q)| p.distance(*q) * cm / dt)
                .fold(0.0, f64::max)
        })
        .collect()
}

/// Standing means the whole body still (every joint under 20 cm/s), not only the feet planted
/// and the hips still: PFNN's `LocomotionFlat09_000.bvh` stands at its start, and
/// `NewCaptures10_000.bvh`, whose hands move over planted feet and still hips, does not.
#[test]
fn standing_stretches_hold_the_whole_body_still() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let still = take(&shared.join("mocap/pfnn-edinburgh/LocomotionFlat09_000.bvh"));
    let seg = segment_steps(&still, &StepParams::default()).unwrap();
    assert!(!seg.standing.is_empty(), "no standing stretch");
    for &(s, e) in &seg.standing {
        assert!(e - s >= (0.5 * seg.fps).round() as usize, "{s}..{e}");
        let fastest = fastest_joint_cm_s(&still, s..e)
            .into_iter()
            .fold(0.0, f64::max);
        eprintln!("standing {s}..{e}: fastest joint {fastest:.1} cm/s");
        assert!(fastest < 20.0, "{s}..{e}: a joint at {fastest} cm/s");
    }
    let hands = take(&shared.join("mocap/pfnn-edinburgh/NewCaptures10_000.bvh"));
    let seg = segment_steps(&hands, &StepParams::default()).unwrap();
    assert!(seg.standing.is_empty(), "{:?}", seg.standing);
    let half_second = (0.5 * seg.fps) as usize;
    let fastest = fastest_joint_cm_s(&hands, 0..half_second)
        .into_iter()
        .fold(0.0, f64::max);
    eprintln!("NewCaptures10_000, first 0.5 s: fastest joint {fastest:.1} cm/s");
    assert!(fastest > 20.0, "{fastest}");
}

#[test]
fn a_cmu_rig_take_has_end_steps_into_rest_and_standing() {
    use motion_atlas::motion::StepKind;
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let path = shared.join("mocap/cmu-cgspeed/01_01.bvh");
    let take = take(&path);
    let seg = segment_steps(&take, &StepParams::default()).unwrap();
    let stand = (0.5 * seg.fps).round() as usize;
    for &(s, e) in &seg.standing {
        assert!(e - s >= stand, "{s}..{e} is shorter than 0.5 s");
        let planted = |c: &[(usize, usize)]| c.iter().any(|&(a, b)| a <= s && e <= b);
        assert!(
            planted(&seg.left_contacts) && planted(&seg.right_contacts),
            "{s}..{e}"
        );
    }
    let ends: Vec<_> = seg
        .steps
        .iter()
        .filter(|s| s.kind == StepKind::End)
        .collect();
    assert!(!ends.is_empty(), "no end step in {:?}", seg.steps);
    let lead = (0.25 * seg.fps).round() as usize;
    for end in ends {
        // It begins at a strike of its stance foot and its last 0.25 s are at rest (both feet
        // planted; CMU-rig units are not centimetres, so only the feet are checked here).
        let stance = match end.side {
            Side::Left => &seg.left_contacts,
            Side::Right => &seg.right_contacts,
        };
        assert!(stance.iter().any(|c| c.0 == end.start), "{end:?}");
        let planted = |c: &[(usize, usize)], f: usize| c.iter().any(|&(a, b)| a <= f && f < b);
        assert!(
            (end.end - lead..end.end)
                .all(|f| planted(&seg.left_contacts, f) && planted(&seg.right_contacts, f)),
            "{end:?}"
        );
    }
}

#[test]
fn a_mirrored_take_swaps_the_stance_sides_of_every_step() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let path = shared.join("mocap/bandai-namco/dataset-2/data/dataset-2_walk_normal_001.bvh");
    let take = take(&path);
    let mirror = motion_atlas::motion::mirrored(&take).unwrap();
    // Twice is the original.
    let twice = motion_atlas::motion::mirrored(&mirror).unwrap();
    for f in [0, 100, 200] {
        let (a, b) = (take.positions(f), twice.positions(f));
        let worst = a
            .iter()
            .zip(&b)
            .map(|(p, q)| p.distance(*q))
            .fold(0.0, f64::max);
        eprintln!("frame {f}: mirrored twice, largest joint distance {worst:.2e} cm");
        assert!(worst < 1e-9, "frame {f}: {worst} cm");
    }
    // The body is reflected: the mirrored left foot is where the right foot was, reflected in
    // a vertical plane (its height the same, to the rig's own left–right differences of up to
    // 0.04 cm per bone).
    let sk = &take.skeleton;
    let (l, r) = (
        motion_atlas::motion::find_foot(sk, Side::Left).unwrap(),
        motion_atlas::motion::find_foot(sk, Side::Right).unwrap(),
    );
    let up = sk.up.vector();
    for f in [0, 50, 150] {
        let (p, q) = (take.positions(f), mirror.positions(f));
        let (a, b) = (p[r].dot(up), q[l].dot(up));
        eprintln!("frame {f}: right foot height {a:.3}, mirrored left foot {b:.3}");
        assert!((a - b).abs() < 0.05, "frame {f}: {a} vs {b}");
    }
    let a = segment_steps(&take, &StepParams::default()).unwrap();
    let b = segment_steps(&mirror, &StepParams::default()).unwrap();
    assert_eq!(a.left_contacts, b.right_contacts);
    assert_eq!(a.right_contacts, b.left_contacts);
    assert_eq!(a.steps.len(), b.steps.len());
    for (x, y) in a.steps.iter().zip(&b.steps) {
        assert_eq!((x.start, x.end, x.kind), (y.start, y.end, y.kind));
        assert_eq!(x.side, y.side.other());
    }
}

/// A raised hand held still is a gesture, not standing: the Bandai right-hand raises hold the
/// hand up for 0.5–1.7 s over planted feet, every joint slower than 20 cm/s, and give no
/// standing stretch, since the hand is above its elbow there.
#[test]
fn a_raised_hand_held_still_is_not_standing() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let data = shared.join("mocap/bandai-namco/dataset-2/data");
    for name in [
        "dataset-2_raise-up-right-hand_normal_001.bvh",
        "dataset-2_raise-up-right-hand_elderly_002.bvh",
    ] {
        let raise = take(&data.join(name));
        let seg = segment_steps(&raise, &StepParams::default()).unwrap();
        assert!(seg.standing.is_empty(), "{name}: {:?}", seg.standing);
        // The hold is still: some 0.5 s with every joint under 20 cm/s, the hand up.
        let half_second = (0.5 * seg.fps).round() as usize;
        let speeds = fastest_joint_cm_s(&raise, 0..raise.num_frames());
        let hold = (0..speeds.len().saturating_sub(half_second))
            .find(|&f| speeds[f..f + half_second].iter().all(|v| *v < 20.0))
            .unwrap_or_else(|| panic!("{name}: no still 0.5 s"));
        let sk = &raise.skeleton;
        let hand = sk.joint_index("Hand_R").unwrap();
        let elbow = sk.joints[hand].parent.unwrap();
        let mut pose = motion_atlas::motion::Pose::new(sk);
        pose.compute(&raise, hold + half_second / 2);
        let up = sk.up.vector();
        let (h, e) = (pose.positions[hand].dot(up), pose.positions[elbow].dot(up));
        eprintln!("{name}: still from frame {hold}, hand {h:.0} cm, elbow {e:.0} cm high");
        assert!(h > e, "{name}: the hand hangs in the still stretch");
    }
}
