//! Frame time of the editor's UI code on a model of 300 blocks: the CPU side of a frame
//! (the editor's panels, egui layout and tessellation; no GPU). Prints mean, p95 and
//! max for an idle canvas under a moving pointer and for a block being dragged:
//!
//!     cargo test -p servoscope-editor --test frame_time -- --ignored --nocapture
//!
//! (the workspace's test profile is optimised; `--profile dev` measures the debug build
//! that `cargo run` gives).

use egui::{Event, Pos2, RawInput, Rect};
use servoscope_editor::canvas::Key;
use servoscope_editor::document::Document;
use servoscope_editor::edit::{add_block, connect, Target};
use servoscope_editor::App;
use servoscope_engine::diagram::{Diagram, Inport, Outport};
use servoscope_engine::Quantity;
use std::time::{Duration, Instant};

const BLOCKS: usize = 300;
const FRAMES: usize = 120;

/// A chain of gains with a sum every tenth block fed from two blocks back, laid out
/// on a grid: 300 blocks, ~330 wires.
fn big_model() -> Diagram {
    let mut d = Diagram::default();
    d.inports.push(Inport {
        name: "u".into(),
        quantity: Quantity::Signal,
        default: 0.0,
    });
    let mut prev = "u".to_string();
    let mut before = "u".to_string();
    for i in 0..BLOCKS {
        let pos = (180.0 * (i % 20) as f32, 120.0 * (i / 20) as f32);
        let kind = if i % 10 == 9 { "sum" } else { "gain" };
        let name = add_block(&mut d, kind, pos);
        let first = if kind == "sum" { "u1" } else { "u" };
        connect(&mut d, &prev, &Target::Input(format!("{name}.{first}")));
        if kind == "sum" {
            connect(&mut d, &before, &Target::Input(format!("{name}.u2")));
        }
        before = std::mem::replace(&mut prev, format!("{name}.y"));
    }
    d.outports.push(Outport {
        name: "y".into(),
        from: prev,
    });
    d
}

struct Stats {
    mean: Duration,
    p95: Duration,
    max: Duration,
}

impl std::fmt::Display for Stats {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        write!(
            f,
            "mean {:.2} ms, p95 {:.2} ms, max {:.2} ms",
            ms(self.mean),
            ms(self.p95),
            ms(self.max)
        )
    }
}

/// Runs frames with the events `input(k)` gives for frame `k`; times each.
fn frames(
    ctx: &egui::Context,
    app: &mut App,
    n: usize,
    mut input: impl FnMut(usize) -> Vec<Event>,
) -> Stats {
    let mut times = Vec::with_capacity(n);
    for k in 0..n {
        let raw = RawInput {
            screen_rect: Some(Rect::from_min_size(Pos2::ZERO, egui::vec2(1400.0, 900.0))),
            events: input(k),
            predicted_dt: 1.0 / 60.0,
            ..Default::default()
        };
        let t0 = Instant::now();
        let mut out = ctx.run_ui(raw, |ui| app.ui(ui));
        let _meshes = ctx.tessellate(out.shapes, out.pixels_per_point);
        out.textures_delta.clear();
        times.push(t0.elapsed());
    }
    times.sort();
    Stats {
        mean: times.iter().sum::<Duration>() / n as u32,
        p95: times[n * 95 / 100],
        max: times[n - 1],
    }
}

#[test]
#[ignore = "a measurement: run it with --ignored --nocapture"]
fn frame_time_of_a_300_block_model() {
    let cfg = tempfile::tempdir().unwrap();
    let mut app = App::new(servoscope_blocks::registry(), cfg.path().to_path_buf());
    app.set_live_tuning(false);
    let d = big_model();
    let wires: usize = d.wires.iter().map(|w| w.to.len()).sum();
    app.add_document(Document::new(d, None));
    let ctx = egui::Context::default();
    // First frames: fonts, node sizes, the graph built once.
    let first = frames(&ctx, &mut app, 1, |_| Vec::new());
    frames(&ctx, &mut app, 10, |_| Vec::new());
    assert!(
        app.tab().unwrap().check.is_ok(),
        "{:?}",
        app.tab().unwrap().check
    );

    let hover = |k: usize| {
        let a = k as f32 * 0.1;
        vec![Event::PointerMoved(Pos2::new(
            580.0 + 200.0 * a.cos(),
            280.0 + 120.0 * a.sin(),
        ))]
    };
    let idle = frames(&ctx, &mut app, FRAMES, hover);

    // Drag the block gain1 across the canvas, one small step a frame.
    let layer = Key {
        tab: app.tab().unwrap().id,
        ..Default::default()
    }
    .layer();
    let zoom = ctx.layer_transform_to_global(layer).unwrap_or_default();
    let start = zoom * Pos2::new(30.0, 10.0);
    let button = |pos, pressed| Event::PointerButton {
        pos,
        button: egui::PointerButton::Primary,
        pressed,
        modifiers: egui::Modifiers::NONE,
    };
    let drag = frames(&ctx, &mut app, FRAMES, |k| {
        let p = start + egui::vec2(k as f32, 0.5 * k as f32);
        match k {
            0 => vec![Event::PointerMoved(p)],
            1 => vec![button(p, true)],
            _ => vec![Event::PointerMoved(p)],
        }
    });
    let end = start + egui::vec2(FRAMES as f32, 0.5 * FRAMES as f32);
    frames(&ctx, &mut app, 2, |_| vec![button(end, false)]);
    let moved = app.doc().unwrap().diagram.layout["gain1"];

    println!("{BLOCKS} blocks, {wires} wires, {FRAMES} frames each");
    println!("first frame: {}", first.max.as_secs_f64() * 1e3);
    println!("idle, pointer moving: {idle}");
    println!("dragging a block:     {drag}");
    println!("gain1 dragged to {moved:?}");
    assert_ne!(moved, (0.0, 0.0), "the drag moved the block");
}
