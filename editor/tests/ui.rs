//! The editor driven like a user, in the kittest harness (no window, no GPU).

use egui::{Key, Modifiers};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use servoscope_analysis::experiment::Experiment;
use servoscope_editor::diagnose::{Diagnoser, Findings, Proposal};
use servoscope_editor::edit::source_of;
use servoscope_editor::{App, Command};
use servoscope_engine::diagram::Diagram;
use std::path::Path;
use std::time::{Duration, Instant};

fn harness(config: &Path) -> Harness<'static, App> {
    let app = App::new(servoscope_blocks::registry(), config.to_path_buf());
    Harness::builder()
        .with_size([1400.0, 900.0])
        .with_max_steps(40)
        .build_ui_state(|ui, app: &mut App| app.ui(ui), app)
}

/// Steps the UI until the run in progress has finished (or `limit` passes).
fn wait_for_run(h: &mut Harness<'_, App>, limit: Duration) {
    let t0 = Instant::now();
    while h.state().is_running() {
        assert!(t0.elapsed() < limit, "run did not finish in {limit:?}");
        std::thread::sleep(Duration::from_millis(20));
        h.step();
    }
    h.run();
}

fn rename(from: &str, to: &str) -> Command {
    Command::Rename {
        from: from.into(),
        to: to.into(),
    }
}

fn pick(h: &mut Harness<'_, App>, combo: &str, option: &str) {
    h.get_by_label(combo).click();
    h.run();
    h.get_by_label(option).click();
    h.run();
}

fn type_into(h: &mut Harness<'_, App>, field: &str, text: &str) {
    h.get_by_label(field).focus();
    h.run();
    h.get_by_label(field).type_text(text);
    h.run();
}

#[test]
fn open_reference_model_add_connect_run_undo() {
    let cfg = tempfile::tempdir().unwrap();
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/ddv_actuator.ron");
    let reg = servoscope_blocks::registry();
    let d = servoscope_engine::load::load_diagram(&model).unwrap();
    let missing: Vec<&str> = d
        .blocks
        .values()
        .map(|b| b.kind.as_str())
        .filter(|k| reg.get(k).is_none())
        .collect();
    if !missing.is_empty() {
        eprintln!("skipped: ddv_actuator needs unregistered blocks {missing:?}");
        return;
    }
    let mut h = harness(cfg.path());
    h.run();
    h.get_by_label("ddv_actuator.ron").click();
    h.run();
    assert_eq!(h.state().tabs().len(), 1);
    assert!(
        h.state().tab().unwrap().check.is_ok(),
        "{:?}",
        h.state().tab().unwrap().check
    );

    // Add a step from the palette and make it a 1 mm position command.
    h.get_by_label("step").click();
    h.run();
    assert!(h
        .state()
        .doc()
        .unwrap()
        .diagram
        .blocks
        .contains_key("step1"));
    type_into(&mut h, "quantity", "position");
    type_into(&mut h, "after", "0.001");
    let step = &h.state().doc().unwrap().diagram.blocks["step1"];
    assert_eq!(step.params["after"], 0.001.into());

    // Feed the controller's reference from it.
    pick(&mut h, "block", "controller (pid)");
    pick(&mut h, "r (position)", "step1.y");
    let doc = h.state().doc().unwrap();
    assert_eq!(
        source_of(&doc.diagram, "controller.r").as_deref(),
        Some("step1.y")
    );

    // Run and see the piston follow.
    h.get_by_label_contains("▶ Run").click();
    h.step();
    wait_for_run(&mut h, Duration::from_secs(120));
    let runs = &h.state().runs();
    assert_eq!(runs.len(), 1, "status: {:?}", h.state().status());
    let x = runs[0].trace.channel("x").unwrap();
    assert!(
        *x.last().unwrap() > 0.5e-3,
        "x ends at {}",
        x.last().unwrap()
    );
    assert!(
        h.query_by_label("run 1").is_some(),
        "the run is listed in the scopes"
    );

    // Undo the wire, redo it.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    let d = &h.state().doc().unwrap().diagram;
    assert_eq!(source_of(d, "controller.r").as_deref(), Some("x_cmd"));
    h.key_press_modifiers(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    h.run();
    let d = &h.state().doc().unwrap().diagram;
    assert_eq!(source_of(d, "controller.r").as_deref(), Some("step1.y"));
}

/// A stand-in for the engine's diagnose: one step and one effect (gain k = 2), on
/// `experiments` experiments.
struct Fake {
    experiments: usize,
}

impl Diagnoser for Fake {
    fn diagnose(
        &self,
        model: &Diagram,
        exps: &[Experiment],
        _progress: &(dyn Fn(&str) + Sync),
    ) -> Result<Findings, String> {
        assert_eq!(exps.len(), self.experiments);
        let mut better = model.clone();
        better.parameters["k"].value = 2.0.into();
        Ok(Findings {
            ladder: vec![("nominal".into(), 0.3), ("k = 2".into(), 0.01)],
            proposals: vec![Proposal {
                label: "gain k = 2".into(),
                summary: "doubles the gain".into(),
                diagram: better,
                candidate: None,
            }],
            headline: "missing: gain k = 2; the error falls from 30 % to 1 %".into(),
            ..Findings::default()
        })
    }
}

const GAIN: &str = r#"Model(
    name: "gain",
    parameters: {"k": (value: 1.0, bounds: (0.5, 3.0))},
    inports: [(name: "u", quantity: signal)],
    outports: [(name: "y", from: "g.y")],
    blocks: {"g": (kind: "gain", params: {"k": "k"})},
    wires: [(from: "u", to: ["g.u"])],
    simulation: (solver: "rk4", dt: 0.01, t_end: 1.0),
)
"#;

#[test]
fn measurement_overlay_fit_and_diagnose_effect() {
    let cfg = tempfile::tempdir().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("gain.ron");
    std::fs::write(&model, GAIN).unwrap();
    let csv = dir.path().join("bench.csv");
    let mut text = String::from("time,u,out\n");
    for i in 0..=50 {
        let t = i as f64 * 0.02;
        text += &format!("{t},{},{}\n", t, 2.0 * t);
    }
    std::fs::write(&csv, text).unwrap();

    let mut h = harness(cfg.path());
    h.state_mut().send(Command::Open(model.clone()));
    h.state_mut()
        .set_diagnoser(std::sync::Arc::new(Fake { experiments: 1 }));
    h.run();

    // Load the CSV, mapping its column "out" to the outport y.
    h.get_by_label("Measurement").click();
    h.run();
    type_into(&mut h, "CSV or suite file", &csv.display().to_string());
    h.get_by_label("Read columns").click();
    h.run();
    pick(&mut h, "out", "y (outport)");
    h.get_by_label("Load measurement").click();
    h.run();
    assert!(
        h.state().measurement().is_some(),
        "{:?}",
        h.state().measurement_error()
    );

    h.get_by_label_contains("▶ Run").click();
    h.step();
    wait_for_run(&mut h, Duration::from_secs(60));
    let fit = h.state().runs()[0]
        .fit
        .clone()
        .expect("run on the data is compared");
    assert_eq!(fit.channels[0].channel, "y");
    assert!(fit.channels[0].nrmse > 0.1, "k = 1 misses the data");
    assert!(h.query_by_label_contains("NRMSE").is_some());

    // Diagnose proposes k = 2; applying it changes the model, undo restores it.
    h.get_by_label("Diagnose").click();
    h.run();
    h.get_by_label("Run diagnosis").click();
    h.step();
    let t0 = Instant::now();
    while h.state().is_diagnosing() && t0.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(10));
        h.step();
    }
    h.run();
    h.get_by_label("apply effect").click();
    h.run();
    let k = |h: &Harness<'_, App>| {
        h.state().doc().unwrap().diagram.parameters["k"]
            .value
            .clone()
    };
    assert_eq!(k(&h), 2.0.into());
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert_eq!(k(&h), 1.0.into());
}

#[test]
fn recovery_is_offered_and_bad_files_give_one_line() {
    let cfg = tempfile::tempdir().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("gain.ron");
    std::fs::write(&model, GAIN).unwrap();

    // A session edits a model and autosaves, then "crashes" (never calls on_exit).
    let mut h = harness(cfg.path());
    h.state_mut().send(Command::Open(model.clone()));
    h.state_mut().set_autosave_interval(Duration::ZERO);
    h.run();
    h.get_by_role_and_label(egui::accesskit::Role::Button, "gain")
        .click();
    h.run();
    assert!(h.state().doc().unwrap().dirty);
    drop(h);

    // The next session offers the autosaved work.
    let mut h = harness(cfg.path());
    h.run();
    h.get_by_label("Recover").click();
    h.run();
    let doc = h.state().doc().expect("recovered document");
    assert!(doc.dirty && doc.diagram.blocks.contains_key("gain1"));
    assert_eq!(doc.path.as_deref(), Some(model.as_path()));

    // Drag a block from the palette onto the canvas.
    let from = h
        .get_by_role_and_label(egui::accesskit::Role::Button, "sum")
        .rect()
        .center();
    let to = egui::pos2(600.0, 300.0);
    let button = |pos, pressed| egui::Event::PointerButton {
        pos,
        button: egui::PointerButton::Primary,
        pressed,
        modifiers: Modifiers::NONE,
    };
    h.event(egui::Event::PointerMoved(from));
    h.event(button(from, true));
    h.step();
    for k in 1..=5 {
        h.event(egui::Event::PointerMoved(
            from + (to - from) * (k as f32 / 5.0),
        ));
        h.step();
    }
    h.event(button(to, false));
    h.run();
    assert!(
        h.state().doc().unwrap().diagram.blocks.contains_key("sum1"),
        "{:?}",
        h.state().status()
    );

    // A broken file is one line in the status bar, not a panic.
    let bad = dir.path().join("bad.ron");
    std::fs::write(&bad, "Model(blocks: {").unwrap();
    h.state_mut().send(Command::Open(bad.clone()));
    h.run();
    let status = h.state().status().cloned().unwrap();
    assert!(status.error && status.text.contains("bad.ron") && !status.text.contains('\n'));
}

/// A model with an inline subsystem `valve` (a gain) between its ports.
const NESTED: &str = r#"Model(
    name: "nested",
    inports: [(name: "u", quantity: signal)],
    outports: [(name: "y", from: "valve.y")],
    blocks: {
        "valve": (kind: "subsystem", inline: (
            inports: [(name: "u", quantity: signal)],
            outports: [(name: "y", from: "g.y")],
            blocks: {"g": (kind: "gain", params: {"k": 2.0})},
            wires: [(from: "u", to: ["g.u"])],
            layout: {"g": (120.0, 60.0)},
        )),
    },
    wires: [(from: "u", to: ["valve.u"])],
    simulation: (solver: "rk4", dt: 0.01, t_end: 1.0),
    layout: {"valve": (200.0, 100.0)},
)
"#;

fn inline_valve(h: &Harness<'_, App>) -> Diagram {
    let b = &h.state().doc().unwrap().diagram.blocks["valve"];
    (**b.inline.as_ref().expect("still inline")).clone()
}

fn double_click(h: &mut Harness<'_, App>, pos: egui::Pos2) {
    h.event(egui::Event::PointerMoved(pos));
    h.step();
    // Both clicks in one frame: the harness's frames are further apart than a double-click.
    for _ in 0..2 {
        for pressed in [true, false] {
            h.input_mut().events.push(egui::Event::PointerButton {
                pos,
                button: egui::PointerButton::Primary,
                pressed,
                modifiers: Modifiers::NONE,
            });
        }
    }
    h.step();
    h.run();
}

#[test]
fn inline_subsystem_opens_in_place_and_edits_write_back() {
    let cfg = tempfile::tempdir().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("nested.ron");
    std::fs::write(&model, NESTED).unwrap();
    let mut h = harness(cfg.path());
    h.state_mut().send(Command::Open(model.clone()));
    h.run();
    assert!(h.state().tab().unwrap().check.is_ok());

    // Double-click the subsystem: its own canvas, with a breadcrumb back.
    let key = servoscope_editor::canvas::Key {
        tab: h.state().tab().unwrap().id,
        ..Default::default()
    };
    // Node rects are reported in the canvas layer's coordinates.
    let zoom = h.ctx.layer_transform_to_global(key.layer()).unwrap();
    let at = zoom * h.get_by_label("valve").rect().center();
    double_click(&mut h, at);
    assert_eq!(h.state().tab().unwrap().view, ["valve"]);
    let crumbs = h.query_all_by_label("nested.ron").count();
    assert_eq!(crumbs, 2, "the tab and the breadcrumb's root");
    assert!(h.query_by_label("g").is_some(), "the inner block is shown");
    assert!(h.query_by_label("valve").is_some(), "breadcrumb leaf");

    // A block added here lands in the inline model; the layout inside is kept.
    h.get_by_label("sum").click();
    h.run();
    let inner = inline_valve(&h);
    assert!(inner.blocks.contains_key("sum1"));
    assert_eq!(inner.layout["g"], (120.0, 60.0));
    let root = &h.state().doc().unwrap().diagram;
    assert_eq!(root.blocks.len(), 1, "the model's own blocks are unchanged");

    // Rename inside the subsystem: its wires follow.
    h.state_mut().send(rename("g", "amp"));
    h.run();
    let inner = inline_valve(&h);
    assert_eq!(inner.outports[0].from, "amp.y");
    assert_eq!(source_of(&inner, "amp.u").as_deref(), Some("u"));

    // One history for the document: undo reaches into the subsystem.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert!(inline_valve(&h).blocks.contains_key("g"));
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert!(!inline_valve(&h).blocks.contains_key("sum1"));
    h.key_press_modifiers(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    h.run();

    // Back to the model, save, and the file holds the edited subsystem.
    h.get_by_label("⬅ Back").click();
    h.run();
    assert!(h.state().tab().unwrap().view.is_empty());
    assert!(h.query_by_label("⬅ Back").is_none());
    h.key_press_modifiers(Modifiers::COMMAND, Key::S);
    h.run();
    let saved = servoscope_engine::load::load_diagram(&model).unwrap();
    let inner = saved.blocks["valve"].inline.as_ref().unwrap();
    assert!(inner.blocks.contains_key("sum1"));
    assert_eq!(inner.layout["g"], (120.0, 60.0));
}

#[test]
fn subsystem_file_opens_as_its_own_document() {
    let cfg = tempfile::tempdir().unwrap();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("inner.ron"), GAIN).unwrap();
    let outer_text = r#"Model(
    name: "outer",
    inports: [(name: "x", quantity: signal)],
    outports: [(name: "z", from: "amp.y")],
    blocks: {"amp": (kind: "subsystem", file: "inner.ron")},
    wires: [(from: "x", to: ["amp.u"])],
)
"#;
    let outer = dir.path().join("outer.ron");
    std::fs::write(&outer, outer_text).unwrap();
    let mut h = harness(cfg.path());
    h.state_mut().send(Command::Open(outer.clone()));
    h.run();

    // Open it from the inspector.
    pick(&mut h, "block", "amp (subsystem)");
    h.get_by_label("Open subsystem").click();
    h.run();
    assert_eq!(h.state().tabs().len(), 2);
    let tab = h.state().tab().unwrap();
    assert_eq!(
        tab.doc.path.as_deref(),
        Some(dir.path().join("inner.ron").as_path())
    );
    assert!(h.query_by_label("amp (inner.ron)").is_some(), "breadcrumb");

    // Its edits are saved to its own file; the parent file is untouched.
    h.get_by_label("sum").click();
    h.run();
    h.key_press_modifiers(Modifiers::COMMAND, Key::S);
    h.run();
    let inner = servoscope_engine::load::load_diagram(&dir.path().join("inner.ron")).unwrap();
    assert!(inner.blocks.contains_key("sum1"));
    assert_eq!(std::fs::read_to_string(&outer).unwrap(), outer_text);

    // Back returns to the parent tab; opening again reuses the open tab.
    h.get_by_label("⬅ Back").click();
    h.run();
    assert_eq!(h.state().active(), 0);
    h.state_mut().send(Command::OpenSubsystem("amp".into()));
    h.run();
    assert_eq!((h.state().tabs().len(), h.state().active()), (2, 1));
}

#[test]
fn rename_from_the_inspector_with_f2() {
    let cfg = tempfile::tempdir().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("gain.ron");
    std::fs::write(&model, GAIN).unwrap();
    let mut h = harness(cfg.path());
    h.state_mut().send(Command::Open(model.clone()));
    h.run();
    pick(&mut h, "block", "g (gain)");

    // F2 puts the cursor in the name field with the name selected: typing replaces it.
    h.key_press(Key::F2);
    h.run();
    h.get_by_label("block name").type_text("amp");
    h.run();
    h.key_press(Key::Enter);
    h.run();
    let d = &h.state().doc().unwrap().diagram;
    assert_eq!(d.blocks.keys().collect::<Vec<_>>(), ["amp"]);
    assert_eq!(source_of(d, "amp.u").as_deref(), Some("u"));
    assert_eq!(d.outports[0].from, "amp.y");
    assert_eq!(h.state().inspected(), Some("amp"));
    assert!(h.state().tab().unwrap().check.is_ok());

    // Refused names leave the model alone and say why.
    for (bad, why) in [("u", "inport"), ("", "empty"), ("a.b", "'.'")] {
        h.state_mut().send(rename("amp", bad));
        h.run();
        let status = h.state().status().cloned().unwrap();
        assert!(
            status.error && status.text.contains(why),
            "{bad:?}: {status:?}"
        );
        assert!(h.state().doc().unwrap().diagram.blocks.contains_key("amp"));
    }

    // One undo step restores the old name and its wires.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    let d = &h.state().doc().unwrap().diagram;
    assert_eq!(d.blocks.keys().collect::<Vec<_>>(), ["g"]);
    assert_eq!(d.outports[0].from, "g.y");
}

#[test]
fn open_and_save_as_use_the_in_app_dialogs_without_system_ones() {
    let cfg = tempfile::tempdir().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("gain.ron");
    std::fs::write(&model, GAIN).unwrap();
    let mut h = harness(cfg.path());
    assert!(
        !h.state().native_dialogs(),
        "tests cannot drive a system dialog"
    );
    h.run();
    h.get_by_label("Open…").click(); // on the welcome page
    h.run();
    assert!(
        h.query_by_label("Open model").is_some(),
        "the in-app window"
    );
    type_into(&mut h, "path", &model.display().to_string());
    h.get_by_label("Open").click();
    h.run();
    assert_eq!(h.state().tabs().len(), 1);

    // Save as: the in-app dialog proposes the current path; Escape closes it.
    let save_as = |h: &mut Harness<'_, App>| {
        h.get_by_label("File").click();
        h.run();
        h.get_by_label_contains("Save as…").click();
        h.run();
    };
    save_as(&mut h);
    assert_eq!(
        h.get_by_label("path").value().as_deref(),
        Some(model.display().to_string().as_str())
    );
    h.key_press(Key::Escape);
    h.run();
    assert!(
        h.query_by_label("Save model as").is_none(),
        "Escape cancels"
    );
    save_as(&mut h);
    let copy = dir.path().join("copy.ron");
    h.get_by_label("path").focus();
    h.key_press_modifiers(Modifiers::COMMAND, Key::A);
    h.run();
    h.get_by_label("path")
        .type_text(&copy.display().to_string());
    h.run();
    h.get_by_label("Save").click();
    h.run();
    assert!(copy.exists());
    assert_eq!(
        h.state().doc().unwrap().path.as_deref(),
        Some(copy.as_path())
    );
}

#[test]
fn a_block_drags_by_its_title_as_one_undo_step() {
    let cfg = tempfile::tempdir().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("nested.ron");
    std::fs::write(&model, NESTED).unwrap();
    let mut h = harness(cfg.path());
    h.state_mut().send(Command::Open(model.clone()));
    h.run();
    let key = servoscope_editor::canvas::Key {
        tab: h.state().tab().unwrap().id,
        ..Default::default()
    };
    let zoom = h.ctx.layer_transform_to_global(key.layer()).unwrap();
    let from = zoom * h.get_by_label("valve").rect().center();
    let button = |pos, pressed| egui::Event::PointerButton {
        pos,
        button: egui::PointerButton::Primary,
        pressed,
        modifiers: Modifiers::NONE,
    };
    h.event(egui::Event::PointerMoved(from));
    h.event(button(from, true));
    for k in 1..=5 {
        h.event(egui::Event::PointerMoved(
            from + egui::vec2(12.0 * k as f32, 0.0),
        ));
    }
    h.event(button(from + egui::vec2(60.0, 0.0), false));
    h.run();
    let (x, y) = h.state().doc().unwrap().diagram.layout["valve"];
    assert!(x > 230.0 && y == 100.0, "moved to {x}, {y}");
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert_eq!(
        h.state().doc().unwrap().diagram.layout["valve"],
        (200.0, 100.0)
    );
}

/// Where a node's title is on the screen (nodes live in the zoomed canvas layer).
fn node_at(h: &Harness<'_, App>, title: &str) -> egui::Pos2 {
    let key = servoscope_editor::canvas::Key {
        tab: h.state().tab().unwrap().id,
        view: h.state().tab().unwrap().view.clone(),
        ..Default::default()
    };
    let zoom = h.ctx.layer_transform_to_global(key.layer()).unwrap();
    zoom * h.get_by_label(title).rect().center()
}

/// A mouse click at `pos` with `modifiers` held.
fn click_at(h: &mut Harness<'_, App>, pos: egui::Pos2, modifiers: Modifiers) {
    h.event(egui::Event::ModifiersChanged(modifiers));
    h.event(egui::Event::PointerMoved(pos));
    h.step();
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers,
        });
        h.step();
    }
    h.event(egui::Event::ModifiersChanged(Modifiers::NONE));
    h.run();
}

#[test]
fn a_model_built_from_scratch_runs_saves_and_checks() {
    let cfg = tempfile::tempdir().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(cfg.path());
    h.run();
    h.get_by_label("New model").click();
    h.run();

    // step -> first-order lag -> outport, all from the palette.
    for kind in ["step", "first_order_lag", "outport"] {
        let entry = || h.get_by_role_and_label(egui::accesskit::Role::Button, kind);
        entry().scroll_to_me();
        h.run();
        h.get_by_role_and_label(egui::accesskit::Role::Button, kind)
            .click();
        h.run();
    }
    let d = &h.state().doc().unwrap().diagram;
    assert_eq!(
        d.blocks.keys().collect::<Vec<_>>(),
        ["step1", "first_order_lag1"]
    );
    assert_eq!(d.outports.len(), 1, "the palette's outport is an outport");
    pick(&mut h, "block", "first_order_lag1 (first_order_lag)");
    type_into(&mut h, "tau", "0.25");
    pick(&mut h, "u (signal)", "step1.y");
    pick(&mut h, "block", "(model)");
    pick(&mut h, "outport out1", "first_order_lag1.y");
    assert!(
        h.state().tab().unwrap().check.is_ok(),
        "{:?}",
        h.state().tab().unwrap().check
    );

    // Run: the trace is the lag's step response.
    h.key_press(Key::F5);
    h.run();
    wait_for_run(&mut h, Duration::from_secs(60));
    let run = &h.state().runs()[0];
    let y = run.trace.channel("out1").expect("the outport is plotted");
    let t_end = *run.trace.time.last().unwrap();
    let exact = 1.0 - (-t_end / 0.25f64).exp();
    assert!((y.last().unwrap() - exact).abs() < 1e-4, "{y:?}");
    assert!(h.query_all_by_label_contains("out1").next().is_some());

    // Save (no file yet: the in-app prompt asks where), then check it as the CLI would.
    let file = dir.path().join("lag.ron");
    h.key_press_modifiers(Modifiers::COMMAND, Key::S);
    h.run();
    type_into(&mut h, "path", &file.display().to_string());
    h.get_by_label("Save").click();
    h.run();
    assert!(!h.state().doc().unwrap().dirty, "{:?}", h.state().status());
    let saved = servoscope_engine::load::load_diagram(&file).unwrap();
    let reg = servoscope_blocks::registry();
    let source = servoscope_engine::compile::Source::default();
    let scope = servoscope_engine::expr::Scope::new();
    servoscope_engine::compile::compile(&saved, &reg, &source, &scope).expect("compiles");
    let req = servoscope_editor::runner::RunRequest {
        label: "cli".into(),
        diagram: saved,
        path: Some(file),
        saved: true,
        table: None,
        overrides: Default::default(),
        no_data: Default::default(),
        probes: Vec::new(),
    };
    let trace = servoscope_editor::runner::run_blocking(&req, &reg).unwrap();
    assert_eq!(
        trace.names,
        ["out1"],
        "a run of the file writes the outport"
    );
}

#[test]
fn a_pin_is_probed_from_its_menu_and_the_probe_is_saved() {
    let cfg = tempfile::tempdir().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("nested.ron");
    // The nested model without its outport: nothing records valve.y yet.
    let unrecorded = NESTED.replacen(r#"outports: [(name: "y", from: "valve.y")],"#, "", 1);
    std::fs::write(&model, unrecorded).unwrap();
    let mut h = harness(cfg.path());
    h.state_mut().send(Command::Open(model.clone()));
    h.run();
    assert!(h.state().doc().unwrap().diagram.outports.is_empty());
    // The subsystem's output pin "y": right-click its label, Probe.
    let y = h
        .query_all_by_label("y")
        .map(|n| n.rect())
        .min_by(|a, b| a.left().total_cmp(&b.left()))
        .unwrap();
    let key = servoscope_editor::canvas::Key {
        tab: h.state().tab().unwrap().id,
        ..Default::default()
    };
    let zoom = h.ctx.layer_transform_to_global(key.layer()).unwrap();
    let at = zoom * y.center();
    h.event(egui::Event::PointerMoved(at));
    h.step();
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos: at,
            button: egui::PointerButton::Secondary,
            pressed,
            modifiers: Modifiers::NONE,
        });
        h.step();
    }
    h.run();
    h.get_by_label("Probe valve.y").click();
    h.run();
    let d = &h.state().doc().unwrap().diagram;
    let probe = d.outports.iter().find(|o| o.name == "valve_y");
    assert_eq!(
        probe.map(|o| o.from.as_str()),
        Some("valve.y"),
        "{:?}",
        d.outports
    );
    h.key_press_modifiers(Modifiers::COMMAND, Key::S);
    h.run();
    let saved = servoscope_engine::load::load_diagram(&model).unwrap();
    assert!(saved.outports.iter().any(|o| o.name == "valve_y"));
}

/// Three gains in a row.
const GAINS: &str = r#"Model(
    blocks: {"a": (kind: "gain"), "b": (kind: "gain"), "c": (kind: "gain")},
    wires: [(from: "a.y", to: ["b.u"]), (from: "b.y", to: ["c.u"])],
    layout: {"a": (0.0, 0.0), "b": (200.0, 0.0), "c": (400.0, 0.0)},
)
"#;

fn blocks(h: &Harness<'_, App>) -> Vec<String> {
    let d = &h.state().doc().unwrap().diagram;
    d.blocks.keys().cloned().collect()
}

#[test]
fn click_selects_delete_removes_only_the_chosen_and_paste_works() {
    let cfg = tempfile::tempdir().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("gains.ron");
    std::fs::write(&model, GAINS).unwrap();
    let mut h = harness(cfg.path());
    h.state_mut().send(Command::Open(model.clone()));
    h.run();

    // A plain click selects one block; Shift+ and Ctrl+click add to the selection.
    let b = node_at(&h, "b");
    click_at(&mut h, b, Modifiers::NONE);
    assert_eq!(h.state().selected(), ["b"]);
    assert_eq!(h.state().inspected(), Some("b"));
    let c = node_at(&h, "c");
    click_at(&mut h, c, Modifiers::SHIFT);
    let a = node_at(&h, "a");
    click_at(&mut h, a, Modifiers::COMMAND);
    let mut sel = h.state().selected().to_vec();
    sel.sort();
    assert_eq!(sel, ["a", "b", "c"]);
    click_at(&mut h, a, Modifiers::NONE);
    assert_eq!(h.state().selected(), ["a"]);

    // Delete removes it, and nothing else is selected afterwards: a second Delete
    // deletes nothing.
    h.key_press(Key::Delete);
    h.run();
    assert_eq!(blocks(&h), ["b", "c"]);
    assert!(
        h.state().selected().is_empty(),
        "{:?}",
        h.state().selected()
    );
    h.key_press(Key::Delete);
    h.run();
    assert_eq!(blocks(&h), ["b", "c"]);

    // Copy and paste with the keys: the editor keeps its own clipboard.
    let b = node_at(&h, "b");
    click_at(&mut h, b, Modifiers::NONE);
    h.key_press_modifiers(Modifiers::COMMAND, Key::C);
    h.run();
    h.key_press_modifiers(Modifiers::COMMAND, Key::V);
    h.run();
    assert_eq!(blocks(&h), ["b", "c", "b1"]);

    // Cut takes the selection away; Edit › Paste brings it back.
    let c = node_at(&h, "c");
    click_at(&mut h, c, Modifiers::NONE);
    h.key_press_modifiers(Modifiers::COMMAND, Key::X);
    h.run();
    assert_eq!(blocks(&h), ["b", "b1"]);
    h.get_by_label("Edit").click();
    h.run();
    h.get_by_label_contains("Paste").click();
    h.run();
    assert_eq!(blocks(&h), ["b", "b1", "c"]);

    // Each tab keeps its own selection: a new one has none (Delete there deletes
    // nothing anywhere), and coming back shows the block chosen there.
    let b = node_at(&h, "b");
    click_at(&mut h, b, Modifiers::NONE);
    h.get_by_label("File").click();
    h.run();
    h.get_by_label("New Ctrl+N").click();
    h.run();
    assert!(h.state().selected().is_empty());
    assert_eq!(h.state().inspected(), None);
    h.key_press(Key::Delete);
    h.run();
    h.get_by_label("gains.ron *").click();
    h.run();
    assert_eq!(h.state().selected(), ["b"]);
    assert_eq!(blocks(&h), ["b", "b1", "c"]);
}

#[test]
fn closing_with_unsaved_changes_asks_save_discard_or_cancel() {
    let cfg = tempfile::tempdir().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("gain.ron");
    std::fs::write(&model, GAIN).unwrap();
    let mut h = harness(cfg.path());
    h.state_mut().send(Command::Open(model.clone()));
    h.run();
    h.get_by_role_and_label(egui::accesskit::Role::Button, "sum")
        .click();
    h.run();

    // Closing the tab asks; Escape and Cancel keep it open.
    h.get_by_label("x").click();
    h.run();
    assert!(h.query_by_label_contains("unsaved changes").is_some());
    h.key_press(Key::Escape);
    h.run();
    assert!(!h.state().is_asking_to_save());
    assert_eq!(h.state().tabs().len(), 1);
    h.get_by_label("x").click();
    h.run();
    h.get_by_label("Cancel").click();
    h.run();
    assert_eq!(h.state().tabs().len(), 1);

    // Discard closes it and leaves the file alone.
    h.get_by_label("x").click();
    h.run();
    h.get_by_label("Discard").click();
    h.run();
    assert!(h.state().tabs().is_empty());
    assert_eq!(std::fs::read_to_string(&model).unwrap(), GAIN);

    // Closing the window asks too; Save writes the file, then the window may close.
    h.state_mut().send(Command::Open(model.clone()));
    h.run();
    h.get_by_role_and_label(egui::accesskit::Role::Button, "sum")
        .click();
    h.run();
    h.input_mut()
        .viewports
        .entry(egui::ViewportId::ROOT)
        .or_default()
        .events
        .push(egui::ViewportEvent::Close);
    h.step();
    h.run();
    assert!(h.state().is_asking_to_save());
    assert!(!h.state().may_close());
    h.get_by_label("Save").click();
    h.run();
    assert!(h.state().may_close());
    let saved = servoscope_engine::load::load_diagram(&model).unwrap();
    assert!(saved.blocks.contains_key("sum1"));
}

#[test]
fn recovery_holds_the_latest_state_within_seconds() {
    let cfg = tempfile::tempdir().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("gain.ron");
    std::fs::write(&model, GAIN).unwrap();
    let mut h = harness(cfg.path());
    h.state_mut().send(Command::Open(model.clone()));
    h.run();
    h.get_by_role_and_label(egui::accesskit::Role::Button, "sum")
        .click();
    h.run();
    h.get_by_role_and_label(egui::accesskit::Role::Button, "gain")
        .click();
    h.run();
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    // A few seconds of work, then a crash (no on_exit).
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_millis(2500) {
        std::thread::sleep(Duration::from_millis(50));
        h.step();
    }
    drop(h);

    let mut h = harness(cfg.path());
    h.run();
    assert!(h.query_by_label_contains("unsaved changes").is_some());
    assert!(h.query_by_label_contains("did not close cleanly").is_none());
    h.get_by_label("Recover").click();
    h.run();
    assert_eq!(
        blocks(&h),
        ["g", "sum1"],
        "the state at the crash, undo included"
    );
}

#[test]
fn a_six_experiment_suite_is_run_each_and_diagnosed() {
    let cfg = tempfile::tempdir().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("gain.ron");
    std::fs::write(&model, GAIN).unwrap();
    // Six bench runs of a gain of 2 at different input slopes.
    let mut suite = String::from("(experiments: [\n");
    for k in 1..=6 {
        let rows: String = (0..=50)
            .map(|i| {
                let t = i as f64 * 0.02;
                format!("{t},{},{}\n", k as f64 * t, 2.0 * k as f64 * t)
            })
            .collect();
        std::fs::write(
            dir.path().join(format!("run{k}.csv")),
            format!("time,u,out\n{rows}"),
        )
        .unwrap();
        suite += &format!("    (name: \"slope {k}\", file: \"run{k}.csv\", maps: [\"y=out\"]),\n");
    }
    suite += "])\n";
    let suite_file = dir.path().join("suite.ron");
    std::fs::write(&suite_file, suite).unwrap();

    let mut h = harness(cfg.path());
    h.state_mut().send(Command::Open(model.clone()));
    h.state_mut()
        .set_diagnoser(std::sync::Arc::new(Fake { experiments: 6 }));
    h.run();
    h.get_by_label("Measurement").click();
    h.run();
    type_into(
        &mut h,
        "CSV or suite file",
        &suite_file.display().to_string(),
    );
    h.get_by_label("Load suite").click();
    h.run();
    assert_eq!(
        h.state().measurements().len(),
        6,
        "{:?}",
        h.state().measurement_error()
    );

    // Run each: every experiment gets its error (k = 1 misses them by half).
    h.get_by_label("Run each experiment").click();
    h.run();
    let t0 = Instant::now();
    while h
        .state()
        .measurements()
        .iter()
        .any(|m| m.last_error.is_none())
    {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "runs did not finish"
        );
        std::thread::sleep(Duration::from_millis(20));
        h.step();
    }
    h.run();
    let before: Vec<f64> = h
        .state()
        .measurements()
        .iter()
        .map(|m| m.last_error.unwrap())
        .collect();
    assert!(before.iter().all(|e| *e > 0.1), "{before:?}");
    assert!(
        h.query_by_label("not run").is_none(),
        "an error per experiment"
    );

    // Diagnose: the verdict heads the page, the ladder shows its values.
    h.get_by_label("Diagnose").click();
    h.run();
    h.get_by_label("Run diagnosis").click();
    h.step();
    let t0 = Instant::now();
    while h.state().is_diagnosing() && t0.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(10));
        h.step();
    }
    h.run();
    assert!(h.query_by_label_contains("missing: gain k = 2").is_some());
    assert!(
        h.query_by_label("30.000 %").is_some(),
        "the ladder's first value"
    );
    assert!(
        h.query_by_label("1.000 %").is_some(),
        "the ladder's last value"
    );

    // Apply: the model changes and runs again on the chosen experiment; its error falls.
    h.get_by_label("apply effect").click();
    h.run();
    wait_for_run(&mut h, Duration::from_secs(60));
    let after = h.state().measurement().unwrap().last_error.unwrap();
    assert!(
        after < 1e-6 && after < before[0],
        "{after} after, {before:?} before"
    );
    let fit = h.state().runs().last().unwrap().fit.clone().unwrap();
    assert!(fit.error() < 1e-6);
}

/// A mouse click with `button` at `pos`.
fn click_with(h: &mut Harness<'_, App>, pos: egui::Pos2, button: egui::PointerButton) {
    h.event(egui::Event::PointerMoved(pos));
    h.step();
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos,
            button,
            pressed,
            modifiers: Modifiers::NONE,
        });
        h.step();
    }
    h.run();
}

#[test]
fn wires_route_around_blocks_and_a_right_click_on_one_probes_or_deletes_it() {
    use servoscope_editor::edit::{add_block, connect, Target};
    use servoscope_editor::routing::{crosses, CLEARANCE};
    let cfg = tempfile::tempdir().unwrap();
    let mut h = harness(cfg.path());
    h.run();
    // gain1 -> gain3, with gain2 in line between them.
    let mut d = Diagram::default();
    for x in [0.0, 250.0, 500.0] {
        add_block(&mut d, "gain", (x, 0.0));
    }
    connect(&mut d, "gain1.y", &Target::Input("gain3.u".into()));
    let doc = servoscope_editor::document::Document::new(d, None);
    h.state_mut().add_document(doc);
    h.run();

    let (wires, blocks) = h.state().wire_routes();
    assert_eq!((wires.len(), blocks.len()), (1, 3));
    let path = wires[0].path.clone();
    let (from, to) = (path[0], path[path.len() - 1]);
    assert_eq!(
        from.y, to.y,
        "the pins are level: a straight wire would cross gain2"
    );
    assert!(path.len() >= 6, "the wire bends round gain2: {path:?}");
    for s in path[1..path.len() - 1].windows(2) {
        for b in &blocks {
            let w = b.expand(CLEARANCE - 0.5);
            assert!(!crosses(s[0], s[1], w), "{s:?} runs through {b:?}");
        }
    }

    // Right-click the middle of the detour, on the screen: the wire's menu.
    let detour = path
        .windows(2)
        .find(|s| s[0].y == s[1].y && s[0].y != from.y)
        .expect("a horizontal run off the pins' line");
    let key = servoscope_editor::canvas::Key {
        tab: h.state().tab().unwrap().id,
        view: h.state().tab().unwrap().view.clone(),
        ..Default::default()
    };
    let zoom = h.ctx.layer_transform_to_global(key.layer()).unwrap();
    let on_wire = zoom * egui::pos2((detour[0].x + detour[1].x) / 2.0, detour[0].y);
    let wired = |h: &Harness<'_, App>| {
        let d = &h.state().doc().unwrap().diagram;
        d.wires.iter().any(|w| w.to == ["gain3.u"])
    };
    // Beside the wire, a right-click opens no wire menu.
    click_with(
        &mut h,
        on_wire + egui::vec2(0.0, 25.0),
        egui::PointerButton::Secondary,
    );
    assert!(h.query_by_label("Delete wire").is_none());
    h.key_press(Key::Escape);
    h.run();
    click_with(&mut h, on_wire, egui::PointerButton::Secondary);
    h.get_by_label("Delete wire").click();
    h.run();
    assert!(!wired(&h), "the right-clicked wire is deleted");
    assert!(h.state().wire_routes().0.is_empty());
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert!(wired(&h), "undo brings it back");

    // The same menu probes the wire's signal: it becomes an outport.
    click_with(&mut h, on_wire, egui::PointerButton::Secondary);
    h.get_by_label("Probe gain1.y").click();
    h.run();
    let d = &h.state().doc().unwrap().diagram;
    assert!(
        d.outports.iter().any(|o| o.from == "gain1.y"),
        "{:?}",
        d.outports
    );
    assert!(h.query_by_label("Delete wire").is_none(), "the menu closed");
}
