//! The editor driven like a user, in the kittest harness (no window, no GPU).

use egui::{Key, Modifiers};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use servoscope_analysis::experiment::Experiment;
use servoscope_editor::diagnose::{Diagnoser, Diagnosis, Effect};
use servoscope_editor::edit::source_of;
use servoscope_editor::App;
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
    while h.state().runner.is_some() {
        assert!(t0.elapsed() < limit, "run did not finish in {limit:?}");
        std::thread::sleep(Duration::from_millis(20));
        h.step();
    }
    h.run();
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
    assert_eq!(h.state().tabs.len(), 1);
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
    h.get_by_label("▶ Run").click();
    h.step();
    wait_for_run(&mut h, Duration::from_secs(120));
    let runs = &h.state().scopes.runs;
    assert_eq!(runs.len(), 1, "status: {:?}", h.state().status);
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

/// A stand-in for the engine's diagnose: one step and one effect (gain k = 2).
struct Fake;

impl Diagnoser for Fake {
    fn diagnose(
        &self,
        model: &Diagram,
        exps: &[Experiment],
        _progress: &(dyn Fn(&str) + Sync),
    ) -> Result<Diagnosis, String> {
        assert_eq!(exps.len(), 1);
        let mut better = model.clone();
        better.parameters["k"].value = 2.0.into();
        Ok(Diagnosis {
            ladder: vec![("nominal".into(), 0.3), ("k = 2".into(), 0.01)],
            effects: vec![Effect {
                label: "gain k = 2".into(),
                summary: "doubles the gain".into(),
                diagram: better,
            }],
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
    h.state_mut().open_path(&model);
    h.state_mut().diagnoser = std::sync::Arc::new(Fake);
    h.run();

    // Load the CSV, mapping its column "out" to the outport y.
    h.get_by_label("Measurement").click();
    h.run();
    type_into(&mut h, "CSV file", &csv.display().to_string());
    h.get_by_label("Read columns").click();
    h.run();
    pick(&mut h, "out", "y (outport)");
    h.get_by_label("Load measurement").click();
    h.run();
    assert!(
        h.state().measurement.is_some(),
        "{:?}",
        h.state().measure_dialog.error
    );

    h.get_by_label("▶ Run").click();
    h.step();
    wait_for_run(&mut h, Duration::from_secs(60));
    let fit = h.state().scopes.runs[0]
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
    while h.state().diagnose.pending.is_some() && t0.elapsed() < Duration::from_secs(30) {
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
    h.state_mut().open_path(&model);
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
        h.state().status
    );

    // A broken file is one line in the status bar, not a panic.
    let bad = dir.path().join("bad.ron");
    std::fs::write(&bad, "Model(blocks: {").unwrap();
    h.state_mut().open_path(&bad);
    h.run();
    let status = h.state().status.clone().unwrap();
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
    h.state_mut().open_path(&model);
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
    h.state_mut().rename_block("g", "amp");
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
    h.state_mut().open_path(&outer);
    h.run();

    // Open it from the inspector.
    pick(&mut h, "block", "amp (subsystem)");
    h.get_by_label("Open subsystem").click();
    h.run();
    assert_eq!(h.state().tabs.len(), 2);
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
    assert_eq!(h.state().active, 0);
    h.state_mut().open_subsystem("amp");
    h.run();
    assert_eq!((h.state().tabs.len(), h.state().active), (2, 1));
}

#[test]
fn rename_from_the_inspector_with_f2() {
    let cfg = tempfile::tempdir().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("gain.ron");
    std::fs::write(&model, GAIN).unwrap();
    let mut h = harness(cfg.path());
    h.state_mut().open_path(&model);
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
    assert_eq!(h.state().inspected.as_deref(), Some("amp"));
    assert!(h.state().tab().unwrap().check.is_ok());

    // Refused names leave the model alone and say why.
    for (bad, why) in [("u", "inport"), ("", "empty"), ("a.b", "'.'")] {
        h.state_mut().rename_block("amp", bad);
        h.run();
        let status = h.state().status.clone().unwrap();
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
        !h.state().native_dialogs,
        "tests cannot drive a system dialog"
    );
    h.run();
    h.get_by_label("Open…").click(); // on the welcome page
    h.run();
    assert!(h.state().open_dialog.is_some());
    assert!(
        h.query_by_label("Open model").is_some(),
        "the in-app window"
    );
    h.state_mut().open_dialog = Some(model.display().to_string());
    h.run();
    h.get_by_label("Open").click();
    h.run();
    assert_eq!(h.state().tabs.len(), 1);

    // Save as: the in-app dialog proposes the current path.
    h.get_by_label("File").click();
    h.run();
    h.get_by_label("Save as…").click();
    h.run();
    assert_eq!(
        h.state().save_dialog.as_deref(),
        Some(model.display().to_string().as_str())
    );
    let copy = dir.path().join("copy.ron");
    h.state_mut().save_dialog = Some(copy.display().to_string());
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
    h.state_mut().open_path(&model);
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
