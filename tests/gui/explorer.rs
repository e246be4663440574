//! The explorer's core loop: the demo database, model builds (and their cancel), sampling,
//! selection, export, playback, and the researcher's views.

use super::*;

#[test]
fn explorer_builds_samples_selects_exports_and_reports_bad_files() {
    let mut h = harness(DataSource::Database(demo_toml()));
    step_until(&mut h, "the demo database", |a| {
        a.state.data().db().is_some()
    });
    let clips = h.state().state.current_primitive().unwrap().num_clips();
    assert!(clips > 50, "{clips} demo clips");

    // Build an FPCA model from the Model tab.
    h.state_mut().state.apply(Command::SetMethod(Method::Fpca));
    h.state_mut().state.apply(Command::SetDims(6));
    h.step();
    h.get_by_label("Build").click();
    step_until(&mut h, "the model", |a| !a.state.models().is_empty());
    assert!(h.state().state.current_model().is_some());

    // Sampling: moving a slider changes the sample.
    h.get_by_label("Sampling").click();
    h.step();
    h.step();
    let before = h
        .state()
        .state
        .sampling()
        .sample()
        .cloned()
        .expect("a sample at the mean");
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "latent 1")
        .set_value_accesskit(2.0);
    h.step();
    h.step();
    let after = h.state().state.sampling().sample().cloned().unwrap();
    assert!((h.state().state.sampling().units()[0] - 2.0).abs() < 1e-9);
    assert_ne!(
        before.features, after.features,
        "the slider must change the sample"
    );

    // Ctrl-click in the viewport moves the constraint target there.
    let before_target = h.state().state.sampling().constraint().target;
    let rect = h.state().viewport.last_rect.unwrap();
    let at = rect.center() + egui::vec2(rect.width() * 0.2, -rect.height() * 0.2);
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::COMMAND));
    h.event(egui::Event::PointerMoved(at));
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos: at,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: egui::Modifiers::COMMAND,
        });
    }
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    h.step();
    h.step();
    let target = h.state().state.sampling().constraint().target;
    assert_ne!(target, before_target, "ctrl-click must move the target");
    assert!(target.iter().all(|v| v.is_finite()));

    // Export the sample into a temporary folder and read it back.
    let out = tempfile::tempdir().unwrap();
    h.state_mut()
        .state
        .apply(Command::SetExportDir(out.path().display().to_string()));
    h.step();
    h.get_by_label("Export sample to folder").click();
    h.step();
    // The export runs as a background job: the UI keeps drawing until it is done.
    step_until(&mut h, "the export", |a| {
        a.state.files().running().is_none()
    });
    let files: Vec<PathBuf> = std::fs::read_dir(out.path())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    let bvh = motion_atlas::bvh::Bvh::parse(&std::fs::read(&files[0]).unwrap()).unwrap();
    let take = motion_atlas::motion::Take::from_bvh(&bvh).unwrap();
    assert_eq!(take.num_frames(), after.num_frames);
    assert_eq!(take.skeleton.num_joints(), 21);

    // Latent maps: clicking a point selects its clip.
    h.get_by_label("Latent").click();
    h.step();
    h.get_by_label("Compute latent maps").click();
    step_until(&mut h, "the latent maps", |a| !a.state.latent().is_empty());
    // Let the plots settle their bounds.
    for _ in 0..20 {
        h.step();
    }
    // The most isolated point of the first map (so the click is unambiguous).
    let points: Vec<(usize, egui::Pos2)> = h
        .state()
        .scatter
        .points
        .iter()
        .filter(|(m, _, _)| *m == 0)
        .map(|(_, c, p)| (*c, *p))
        .collect();
    assert_eq!(points.len(), clips);
    let isolation = |i: usize| {
        points
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, q)| q.1.distance(points[i].1))
            .fold(f32::INFINITY, f32::min)
    };
    let best = (0..points.len())
        .filter(|&i| !h.state().state.data().selected().contains(&points[i].0))
        .max_by(|&a, &b| isolation(a).total_cmp(&isolation(b)))
        .unwrap();
    let (clip, pos) = points[best];
    let rect = h.state().scatter.rects[0];
    assert!(rect.contains(pos), "{pos:?} outside the plot {rect:?}");
    click_at(&h, pos);
    h.step();
    h.step();
    let selected: Vec<usize> = h.state().state.data().selected().iter().copied().collect();
    assert_eq!(
        selected,
        vec![clip],
        "clicking the point must select clip {clip}"
    );

    // A malformed BVH: the error names the file and the line, in the log on screen.
    let bad = out.path().join("broken.bvh");
    std::fs::write(&bad, "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n}\n").unwrap();
    h.state_mut()
        .state
        .apply(Command::Open(DataSource::Files(vec![bad.clone()])));
    step_until(&mut h, "the error", |a| a.state.data().loading().is_none());
    let error = h
        .state()
        .state
        .log()
        .messages
        .iter()
        .rev()
        .find(|m| m.level == motion_atlas::app::log::Level::Error)
        .expect("an error message")
        .text
        .clone();
    assert!(
        error.contains("broken.bvh:5:1") && error.contains("OFFSET"),
        "{error}"
    );
    h.step();
    let _ = h
        .get_all_by_label_contains("broken.bvh")
        .next()
        .expect("the error is on screen");
    // The previous data stays loaded.
    assert_eq!(
        h.state().state.current_primitive().unwrap().num_clips(),
        clips
    );
}

#[test]
fn ui_keeps_drawing_while_sfpca_builds() {
    let mut h = harness(DataSource::Database(demo_toml()));
    step_until(&mut h, "the demo database", |a| {
        a.state.data().db().is_some()
    });
    h.state_mut().state.apply(Command::SetMethod(Method::Sfpca));
    h.state_mut().state.apply(Command::SetDims(12));
    h.step();
    h.get_by_label("Build").click();
    h.step();
    assert!(
        h.state().state.models().building().is_some(),
        "the build runs as a job"
    );
    let mut frames_during = 0;
    let mut iterations_seen = std::collections::BTreeSet::new();
    while h.state().state.models().building().is_some() {
        h.step();
        frames_during += 1;
        if let Some((_, job)) = h.state().state.models().building()
            && let Some((it, _)) = job.progress.optimizer()
        {
            iterations_seen.insert(it);
        }
        std::thread::sleep(Duration::from_millis(5));
        assert!(frames_during < 200_000, "the build never finished");
    }
    assert!(
        !h.state().state.models().is_empty(),
        "{:?}",
        h.state().state.log().messages
    );
    // Frames kept coming while the optimizer ran, and they showed its progress live.
    assert!(
        frames_during >= 5,
        "only {frames_during} frames during the build"
    );
    assert!(
        iterations_seen.len() >= 2,
        "the UI saw SFPCA iterations {iterations_seen:?}"
    );
    assert!(h.state().state.frames().during_jobs as usize >= frames_during);
}

#[test]
fn playback_keys_move_the_playhead() {
    let mut h = harness(DataSource::Database(demo_toml()));
    step_until(&mut h, "the demo database", |a| {
        a.state.data().db().is_some()
    });
    h.key_press(egui::Key::Space);
    h.step();
    let playing = h.state().state.playback().playing;
    h.key_press(egui::Key::End);
    h.step();
    let end = h.state().state.playback().last_frame();
    assert_eq!(h.state().state.playback().time, end);
    h.key_press(egui::Key::ArrowLeft);
    h.step();
    assert_eq!(h.state().state.playback().time, end - 1.0);
    h.key_press(egui::Key::Home);
    h.step();
    assert_eq!(h.state().state.playback().time, 0.0);
    assert!(!playing, "space pauses the initially playing clip");
}

#[test]
fn cancel_stops_an_sfpca_build() {
    let mut h = harness(DataSource::Database(demo_toml()));
    step_until(&mut h, "the demo database", |a| {
        a.state.data().db().is_some()
    });
    h.state_mut().state.apply(Command::SetMethod(Method::Sfpca));
    h.state_mut().state.apply(Command::SetDims(15));
    h.step();
    h.get_by_label("Build").click();
    h.step();
    h.step();
    assert!(h.state().state.models().building().is_some());
    h.get_by_label("Cancel").click();
    step_until(&mut h, "the cancelled job to end", |a| {
        a.state.models().building().is_none()
    });
    assert!(
        h.state().state.models().is_empty(),
        "a cancelled build must not leave a model"
    );
    let last = h.state().state.log().last().unwrap();
    assert!(last.text.contains("cancelled"), "{}", last.text);
}

#[test]
fn the_sfpca_start_choice_builds_a_separate_sfpca_model() {
    use motion_atlas::reduce::SfpcaStart;
    let mut h = harness(DataSource::Database(demo_toml()));
    step_until(&mut h, "the demo database", |a| {
        a.state.data().db().is_some()
    });
    h.state_mut().state.apply(Command::SetMethod(Method::Sfpca));
    h.state_mut().state.apply(Command::SetDims(3));
    h.step();
    h.get_by_label("Build").click();
    step_until(&mut h, "the default model", |a| a.state.models().len() == 1);
    let default = h.state().state.current_model().expect("the default model");
    h.get_by_label("oracle").click();
    h.step();
    assert_eq!(h.state().state.models().sfpca_start(), SfpcaStart::Oracle);
    assert!(
        h.state().state.current_model().is_none(),
        "the start is part of the model's settings"
    );
    h.get_by_label("Build").click();
    step_until(&mut h, "the oracle model", |a| a.state.models().len() == 2);
    let oracle = h.state().state.current_model().expect("the oracle model");
    let start = |m: &motion_atlas::stats::MotionModel| match &m.params.reduction.method {
        MethodParams::Sfpca(p) => p.start,
        other => panic!("not SFPCA: {other:?}"),
    };
    assert_eq!(
        (start(&default), start(&oracle)),
        (SfpcaStart::Default, SfpcaStart::Oracle)
    );
    let (rd, ro) = (
        default.sfpca_report().unwrap(),
        oracle.sfpca_report().unwrap(),
    );
    assert!(
        ro.evaluations > rd.evaluations,
        "six full runs: {} against {}",
        ro.evaluations,
        rd.evaluations
    );
    // Other methods ignore the choice.
    h.state_mut().state.apply(Command::SetMethod(Method::Fpca));
    assert_eq!(h.state().state.model_key().sfpca_start, SfpcaStart::Default);
}

#[test]
fn researcher_views_show_weights_variance_and_mixture() {
    let mut h = harness(DataSource::Database(demo_toml()));
    step_until(&mut h, "the demo database", |a| {
        a.state.data().db().is_some()
    });
    h.state_mut().state.apply(Command::SetMethod(Method::Sfpca));
    h.state_mut().state.apply(Command::SetDims(4));
    h.step();
    h.get_by_label("Build").click();
    step_until(&mut h, "the SFPCA model", |a| !a.state.models().is_empty());
    let key = h.state().state.model_key();
    let model = h.state().state.current_model().unwrap();
    let insight = h.state().state.models().insight(&key).unwrap().clone();
    // The model panel says which weights the model uses: the eq. 7 optimum.
    h.step();
    h.get_by_label_contains("weights: optimum");
    // Weights: the SFPCA weights beside the normalization weights, one per feature.
    assert_eq!(
        insight.normalization_weights.len(),
        model.reduction.weights().unwrap().len()
    );
    h.get_by_label("Weights").click();
    h.step();
    h.get_by_label_contains("SFPCA weights: optimum");
    // Explained variance of every method at the model's dims, SFPCA's from the model.
    let methods: Vec<Method> = insight.explained.iter().map(|(m, _)| *m).collect();
    assert_eq!(
        methods,
        vec![Method::Fpca, Method::Nfpca, Method::Sfpca, Method::Pca]
    );
    for (m, ratios) in &insight.explained {
        assert_eq!(ratios.len(), 4, "{m:?}");
        assert!(ratios.windows(2).all(|w| w[0] >= w[1]), "{m:?} {ratios:?}");
        assert!(ratios.iter().sum::<f64>() < 1.0 + 1e-9);
    }
    h.get_by_label("Explained variance").click();
    h.step();
    assert_eq!(h.query_all_by_label_contains("% in 4 dims").count(), 4);
    // Mixture: the BIC / AIC table with the chosen count marked.
    h.get_by_label("Mixture").click();
    h.step();
    h.get_by_label(&format!("{} (chosen)", model.gmm.components()));
}
