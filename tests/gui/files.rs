//! Files, folders and models opened in the background: cancel, steps of opened takes, folders
//! of two skeletons, a model without its database, and cancel of every kind of job.

use super::*;

#[test]
fn file_operations_run_in_the_background_and_can_be_cancelled() {
    let mut h = harness(DataSource::Database(demo_toml()));
    step_until(&mut h, "the demo database", |a| {
        a.state.data().db().is_some()
    });
    h.state_mut().state.apply(Command::SetMethod(Method::Fpca));
    h.state_mut().state.apply(Command::SetDims(4));
    h.step();
    h.get_by_label("Build").click();
    step_until(&mut h, "the model", |a| !a.state.models().is_empty());
    let out = tempfile::tempdir().unwrap();
    // 10,000 random samples: a job; the frame returns at once, and Cancel stops it.
    h.state_mut().state.apply(Command::SetSampleCount(10_000));
    h.state_mut()
        .state
        .apply(Command::ExportRandom(out.path().into()));
    assert!(
        h.state().state.files().running().is_some(),
        "the export is a job"
    );
    h.step();
    h.state_mut().state.apply(Command::CancelAll);
    step_until(&mut h, "the cancelled export", |a| {
        a.state.files().running().is_none()
    });
    let written = std::fs::read_dir(out.path()).unwrap().count();
    assert!(written < 10_000, "{written} files after cancelling");
    let last = h.state().state.log().last().unwrap().text.clone();
    assert!(last.contains("cancelled after"), "{last}");
    // Save and load a model file, both as jobs.
    let file = out.path().join("m.mamodel");
    h.state_mut().state.apply(Command::SaveModel(file.clone()));
    step_until(&mut h, "the save", |a| a.state.files().running().is_none());
    assert!(file.exists());
    let saved = h.state().state.current_model().unwrap();
    h.state_mut().state.apply(Command::SetDims(3));
    assert!(h.state().state.current_model().is_none());
    h.state_mut().state.apply(Command::LoadModel(file.clone()));
    assert!(h.state().state.files().running().is_some());
    step_until(&mut h, "the load", |a| a.state.files().running().is_none());
    // The file's model (a new copy, at its own dims) is the current model again.
    let loaded = h.state().state.current_model().expect("the loaded model");
    assert!(!std::sync::Arc::ptr_eq(&saved, &loaded));
    assert_eq!(
        loaded.spatial_dims(),
        4,
        "{:?}",
        h.state().state.log().messages
    );
}

#[test]
fn opened_files_cut_into_steps_give_both_stance_sides() {
    let files = demo_walks(3);
    let mut h = harness(DataSource::Files(files));
    step_until(&mut h, "the files", |a| a.state.data().db().is_some());
    h.state_mut()
        .state
        .apply(Command::SetRule(motion_atlas::database::Rule::Steps));
    step_until(&mut h, "the steps", |a| {
        a.state.data().loading().is_none()
            && a.state.data().db().is_some_and(|d| d.primitives.len() > 1)
    });
    let names: Vec<String> = h
        .state()
        .state
        .data()
        .db()
        .unwrap()
        .primitives
        .iter()
        .map(|p| p.name.clone())
        .collect();
    // The demo walks start and stop: cycle steps of both sides, start and end steps, standing.
    for expected in ["walk_leftStance", "walk_rightStance", "stand"] {
        assert!(
            names.iter().any(|n| n == expected),
            "{expected} missing from {names:?}"
        );
    }
    assert!(
        names.iter().any(|n| n.starts_with("walkStart_")),
        "{names:?}"
    );
}

#[test]
fn an_opened_folder_of_two_skeletons_shows_both_groups_and_the_files_not_used() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("mixed");
    std::fs::create_dir_all(root.join("demo")).unwrap();
    std::fs::create_dir_all(root.join("other")).unwrap();
    for f in demo_walks(2) {
        std::fs::copy(&f, root.join("demo").join(f.file_name().unwrap())).unwrap();
    }
    // A second skeleton: a two-joint rig.
    std::fs::write(
        root.join("other/tiny.bvh"),
        "HIERARCHY\nROOT Base\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Tip\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 5 0\n  }\n }\n}\nMOTION\nFrames: 5\nFrame Time: 0.033333\n0 0 0 0 0 0 0 0 0\n1 0 0 0 0 0 5 0 0\n2 0 0 0 0 0 10 0 0\n3 0 0 0 0 0 15 0 0\n4 0 0 0 0 0 20 0 0\n",
    )
    .unwrap();
    std::fs::write(
        root.join("broken.bvh"),
        "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n}\n",
    )
    .unwrap();
    let mut h = harness(DataSource::Files(vec![root.clone()]));
    step_until(&mut h, "the folder", |a| {
        a.state.data().loading().is_none() && a.state.data().folder().is_some()
    });
    let folder = h.state().state.data().folder().cloned().unwrap();
    assert_eq!(
        folder.scan.groups.len(),
        2,
        "{:?}",
        h.state().state.log().messages
    );
    assert_eq!(folder.scan.unplaced.len(), 1);
    h.step();
    for g in &folder.scan.groups {
        let _ = h.get_by_label_contains(&format!("group {} ·", g.name));
    }
    let _ = h.get_by_label("1 file(s) not used");
    let _ = h.get_by_label_contains("other-clips");
}

#[test]
fn a_model_opened_without_its_database_is_browsable_sampled_and_exported() {
    use motion_atlas::database::{DatabaseConfig, NoProgress, build_database};
    use motion_atlas::stats::{ModelParams, MotionModel, save_model};
    let toml = demo_toml();
    let db = build_database(&DatabaseConfig::from_path(&toml).unwrap(), &NoProgress).unwrap();
    let model = MotionModel::build(
        &db.primitives[2],
        &db.name,
        &ModelParams::new(Method::Fpca, 4),
        &NoProgress,
    )
    .unwrap();
    let out = tempfile::tempdir().unwrap();
    let file = out.path().join("reach.mamodel");
    save_model(&model, &file).unwrap();
    let mut h = harness(DataSource::Model(file.clone()));
    step_until(&mut h, "the model", |a| a.state.current_model().is_some());
    let state = &h.state().state;
    let p = state
        .current_primitive()
        .expect("a primitive made from the model");
    assert_eq!(p.name, model.name);
    assert_eq!(p.num_clips(), model.num_training_clips());
    assert!(model.mismatch(p).is_none());
    // Its clips are the model's reconstructions: equal to the database's reconstructions.
    let original = &db.primitives[2];
    let coefficients = original.clip_coefficients(1);
    let reconstructed = model.reduction.reconstruct(coefficients);
    let worst = reconstructed
        .iter()
        .zip(p.clip_coefficients(1))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "reconstruction differs by {worst}");
    // Sampling and export work on it.
    h.state_mut().state.apply(Command::RandomSample);
    h.step();
    assert!(h.state().state.sampling().sample().is_some());
    h.state_mut()
        .state
        .apply(Command::ExportSampleInto(out.path().into()));
    step_until(&mut h, "the export", |a| {
        a.state.files().running().is_none()
    });
    let written: Vec<_> = std::fs::read_dir(out.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_some_and(|x| x == "bvh"))
        .collect();
    assert_eq!(written.len(), 1, "{:?}", h.state().state.log().messages);
    let _ = h.get_by_label_contains("model reach");
}

#[test]
fn cancel_all_stops_a_job_of_every_kind() {
    use motion_atlas::app::AppState;
    use motion_atlas::app::jobs::JobKind;
    use motion_atlas::database::{DatabaseConfig, NoProgress, build_database};
    use motion_atlas::stats::{ModelParams, MotionModel};
    let toml = demo_toml();
    let config = DatabaseConfig::from_path(&toml).unwrap();
    let db = build_database(&config, &NoProgress).unwrap();
    let mut state = AppState::new(None);
    state.show_loaded(DataSource::Database(toml.clone()), config, db);
    // An FPCA model to synthesize with (built here, not in a job).
    state.apply(Command::SetMethod(Method::Fpca));
    state.apply(Command::SetDims(10));
    let p = state.current_primitive().unwrap().clone();
    let fpca =
        MotionModel::build(&p, "demo", &ModelParams::new(Method::Fpca, 10), &NoProgress).unwrap();
    state.insert_model(state.model_key(), fpca);
    let models_before = state.models().len();
    let out = tempfile::tempdir().unwrap();
    state.apply_all([
        Command::Synthesize,
        Command::SetSampleCount(10_000),
        Command::ExportRandom(out.path().into()),
        Command::PlayTake,
        // The slow ones: an SFPCA build, curves, maps, a walk building its step models.
        Command::SetMethod(Method::Sfpca),
        Command::SetDims(15),
        Command::BuildModel,
        Command::ComputeCurves,
        Command::ComputeLatent,
        Command::SetWaypoints(vec![glam::DVec3::ZERO, glam::DVec3::new(0.0, 0.0, 400.0)]),
        Command::SynthesizeWalk,
        Command::Open(DataSource::Database(toml)),
    ]);
    let listed = state.jobs().list();
    for kind in JobKind::ALL {
        if kind == JobKind::Dialog {
            continue; // a native dialog cannot open headless
        }
        assert!(
            listed.iter().any(|s| s.kind == kind),
            "no {kind:?} job among {:?}; log {:?}",
            listed
                .iter()
                .map(|s| (s.kind, s.name.clone()))
                .collect::<Vec<_>>(),
            state.log().messages
        );
    }
    assert!(state.jobs().status_line().is_some());
    state.apply(Command::CancelAll);
    // Every job's thread returns and every job leaves the registry.
    let deadline = std::time::Instant::now() + Duration::from_secs(120);
    while state.any_job_running() {
        let left: Vec<_> = state.jobs().list().iter().map(|s| s.name.clone()).collect();
        assert!(
            std::time::Instant::now() < deadline,
            "still running two minutes after cancel-all: {left:?}"
        );
        state.tick(0.0);
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(listed.iter().all(|s| s.progress.thread_finished()));
    state.tick(0.0);
    assert_eq!(
        state.models().len(),
        models_before,
        "a cancelled build left a model"
    );
    assert!(!state.models().has_curves() && state.latent().is_empty());
    assert!(state.walk().result().is_none() && state.data().take().is_none());
    let written = std::fs::read_dir(out.path()).unwrap().count();
    assert!(written < 10_000, "{written} files after cancelling");
}

/// A take with one planted pop (the root jumps 40 cm for one frame): played whole, its pop is
/// marked on the timeline, and clicking the mark takes the playhead to that frame.
#[test]
fn a_planted_pop_is_marked_on_the_timeline_and_a_click_goes_to_it() {
    use motion_atlas::bvh::{Bvh, Channel, write_bvh};
    let walk = demo_walks(1).remove(0);
    let mut bvh = Bvh::from_path(&walk).unwrap();
    let root = &bvh.nodes[0];
    let x = root.first_channel
        + root
            .channels
            .iter()
            .position(|c| *c == Channel::Xposition)
            .unwrap();
    let popped = 40;
    assert!(bvh.frames > 2 * popped);
    bvh.values[popped * bvh.num_channels + x] += 40.0;
    let tmp = tempfile::tempdir().unwrap();
    let fixture = tmp.path().join("popped_walk.bvh");
    write_bvh(&bvh, &mut std::fs::File::create(&fixture).unwrap()).unwrap();

    let mut h = harness(DataSource::Files(vec![fixture]));
    step_until(&mut h, "the file", |a| {
        a.state.data().db().is_some() && a.state.data().loading().is_none()
    });
    h.state_mut().state.apply(Command::PlayTake);
    step_until(&mut h, "the whole take", |a| {
        a.state.data().take().is_some()
    });
    h.step();
    let marks = h.state().state.timeline_marks().to_vec();
    let frames: Vec<usize> = marks.iter().map(|m| m.frame).collect();
    assert_eq!(frames, vec![popped], "{marks:?}");
    h.state_mut().state.playback_mut().time = 0.0;
    h.get_by_label(&format!("pop {popped}")).click();
    h.step();
    let pb = h.state().state.playback();
    assert_eq!(pb.time, popped as f64);
    assert!(!pb.playing);
    let _ = h.get_by_label_contains("1 pop (marked on the timeline)");
}

/// A rule change keeps the selection in its skeleton group: the primitive of the same name
/// there, else the group's first, never the first group's first primitive.
#[test]
fn a_rule_change_keeps_the_selection_in_its_group() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("two-groups");
    std::fs::create_dir_all(root.join("a-walks")).unwrap();
    std::fs::create_dir_all(root.join("b-walks")).unwrap();
    // Two skeletons that walk: the demo's, and the same with its root joint renamed.
    for f in demo_walks(3) {
        let name = f.file_name().unwrap();
        std::fs::copy(&f, root.join("a-walks").join(name)).unwrap();
        let text = std::fs::read_to_string(&f).unwrap();
        std::fs::write(
            root.join("b-walks").join(name),
            text.replace("Hips", "RootBone"),
        )
        .unwrap();
    }
    let mut h = harness(DataSource::Files(vec![root.clone()]));
    step_until(&mut h, "the folder", |a| {
        a.state.data().loading().is_none() && a.state.data().folder().is_some()
    });
    let group_of = |h: &Harness<'static, MotionAtlasApp>| {
        let data = h.state().state.data();
        let folder = data.folder().unwrap();
        let g = folder.primitive_groups[data.primitive_index()];
        folder.scan.groups[g].name.clone()
    };
    let folder = h.state().state.data().folder().cloned().unwrap();
    assert_eq!(
        folder.scan.groups.len(),
        2,
        "{:?}",
        h.state().state.log().messages
    );
    // Select a primitive of the group that does not come first.
    let second = folder
        .primitive_groups
        .iter()
        .position(|&g| g != folder.primitive_groups[0])
        .expect("a primitive of the other group");
    h.state_mut().state.apply(Command::SelectPrimitive(second));
    h.step();
    let before = group_of(&h);
    h.state_mut()
        .state
        .apply(Command::SetRule(motion_atlas::database::Rule::Steps));
    h.step();
    step_until(&mut h, "the steps", |a| {
        a.state.data().loading().is_none()
            && a.state.data().db().is_some_and(|d| d.primitives.len() > 2)
    });
    h.step();
    assert_eq!(group_of(&h), before, "the selection stayed in its group");
    // Cut again (the same rule, rebuilt) with another step primitive of that group selected:
    // it stays selected, though it is not its group's first.
    let folder = h.state().state.data().folder().cloned().unwrap();
    let group = folder
        .scan
        .groups
        .iter()
        .position(|g| g.name == before)
        .unwrap();
    let current = h.state().state.data().primitive_index();
    let other = folder
        .group_primitives(group)
        .into_iter()
        .find(|&i| i != current)
        .expect("a second step primitive");
    h.state_mut().state.apply(Command::SelectPrimitive(other));
    h.step();
    let chosen = h.state().state.data().current().unwrap().name.clone();
    h.state_mut()
        .state
        .apply(Command::SetRule(motion_atlas::database::Rule::Steps));
    h.step();
    step_until(&mut h, "the steps again", |a| {
        a.state.data().loading().is_none()
            && a.state.data().db().is_some_and(|d| d.primitives.len() > 2)
    });
    h.step();
    assert_eq!(group_of(&h), before);
    assert_eq!(h.state().state.data().current().unwrap().name, chosen);
    // A walk uses that group's forward steps and stand only (the Scene tab names them).
    let data = h.state().state.data();
    let folder = data.folder().unwrap();
    let group = folder
        .scan
        .groups
        .iter()
        .position(|g| g.name == before)
        .unwrap();
    let used = data.walk_primitives();
    let names: Vec<&str> = used
        .iter()
        .map(|&i| data.db().unwrap().primitives[i].name.as_str())
        .collect();
    assert!(
        used.iter().all(|&i| folder.primitive_groups[i] == group),
        "{names:?}"
    );
    let prefix = folder.scan.prefix(group);
    for stem in ["walk_leftStance", "walk_rightStance"] {
        assert!(
            names.contains(&format!("{prefix}{stem}").as_str()),
            "{names:?}"
        );
    }
    assert!(
        names.iter().all(|n| {
            let n = n.strip_prefix(&prefix).unwrap();
            n.starts_with("walk_")
                || n.starts_with("walkStart_")
                || n.starts_with("walkEnd_")
                || n == "stand"
        }),
        "{names:?}"
    );
}
