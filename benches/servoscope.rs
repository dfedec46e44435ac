//! Speed figures of Servoscope, each with its ratio to a baseline measured in the same
//! run (machines are noisy; ratios travel). `cargo bench` prints them; BENCHMARKS.md
//! records them.
//!
//! 1. ddv_actuator, RK4 at 12 kHz over the 8 s large sweep: the engine, interpreted and
//!    with its generated kernel (`benches/kernels/`), against a hand-written
//!    implementation of the same equations (`hand_written.rs`, bench code only). The
//!    same equations also run behind a function call and as the engine's kernel, which
//!    shows where the ratio goes.
//! 2. The same model with the default stiff solver over the six reference experiments.
//! 3. The Di Rito tandem actuator, Model 5 (all effects), RK4 at 12 kHz.
//! 4. Hopsan's Position Servo: time to reach the accuracy of Hopsan's 1e-4 s run.
//! 5. Scaling: one model holding N independent actuators (N = 1, 10, 100), and
//!    compiling a model of over 10 000 blocks (its time and its peak heap).
//! 6. diagnose on a reference case (when ../shared is present), 1 and 2 threads.

use hand_written::Form;
use servoscope_analysis::experiment::{run_compiled, Experiment};
use servoscope_analysis::synth::{reference_inputs, REFERENCE_EXPERIMENTS};
use servoscope_engine::diagram::{BlockDef, Diagram, Wire};
use servoscope_engine::expr::Scope;
use servoscope_engine::kernel::Kernel;
use servoscope_engine::Model;
use servoscope_engine::Series;
use std::time::Instant;

mod hand_written;
mod peak_memory;

#[global_allocator]
static HEAP: peak_memory::Counting = peak_memory::Counting;

/// `servoscope codegen models/ddv_actuator.ron -o benches/kernels/ddv_actuator.rs`
#[rustfmt::skip]
#[path = "kernels/ddv_actuator.rs"]
mod ddv_kernel;
/// `servoscope codegen models/fbw_tandem_dirito_m5.ron -o benches/kernels/fbw_tandem_dirito_m5.rs`
#[rustfmt::skip]
#[path = "kernels/fbw_tandem_dirito_m5.rs"]
mod tandem_kernel;

fn ddv() -> Model {
    Model::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/models/ddv_actuator.ron"
    )))
    .unwrap()
}

/// Best of `n` wall times of `f`, in seconds.
fn best_of(n: usize, mut f: impl FnMut()) -> f64 {
    (0..n)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn reference_experiments() -> Vec<Experiment> {
    REFERENCE_EXPERIMENTS
        .iter()
        .map(|n| Experiment::new(*n, reference_inputs(n).unwrap()))
        .collect()
}

fn bench_rk4_against_hand_written() {
    let model = ddv();
    let reg = servoscope_blocks::registry();
    let table = reference_inputs("sweep_large").unwrap();
    let h = 1.0 / 12000.0;
    let mut sim = model.diagram.simulation.clone();
    sim.solver = "rk4".into();
    sim.dt = Some(h);
    // The engine's run on `kernel` (interpreted without): its time and the x channel.
    let engine_run = |kernel: Option<Box<dyn Kernel>>| {
        let t = Instant::now();
        let mut c = model.compile(&reg, &Scope::new()).unwrap();
        if let Some(k) = kernel {
            c.attach_kernel(k).unwrap();
        }
        let tr = run_compiled(&mut c, &table, &sim, &[], &mut |_| true).unwrap();
        (t.elapsed().as_secs_f64(), tr.channel("x").unwrap().to_vec())
    };
    let hand_run = |form: Form| {
        let mut s = Series::new(table.time.clone(), table.column("x_cmd").unwrap().to_vec());
        let t = Instant::now();
        // (one call per form, so that each is compiled for its own form)
        let x = match form {
            Form::Folded => hand_written::run(Form::Folded, &mut s, 8.0, h),
            Form::Opaque => hand_written::run(Form::Opaque, &mut s, 8.0, h),
            Form::Called => hand_written::run(Form::Called, &mut s, 8.0, h),
        };
        (t.elapsed().as_secs_f64(), std::hint::black_box(x))
    };
    // Interleaved, so that all see the same machine; the best of seven each.
    let mut best: [(f64, Vec<f64>); 6] = std::array::from_fn(|_| (f64::INFINITY, Vec::new()));
    for _ in 0..7 {
        let runs = [
            engine_run(None),
            engine_run(Some(Box::new(ddv_kernel::DdvActuator))),
            engine_run(Some(Box::new(hand_written::EquationsKernel(
                hand_written::Params::nominal(true),
            )))),
            hand_run(Form::Folded),
            hand_run(Form::Opaque),
            hand_run(Form::Called),
        ];
        for (b, r) in best.iter_mut().zip(runs) {
            if r.0 < b.0 {
                *b = r;
            }
        }
    }
    let [engine, kernel, floor, hand, opaque, called] = best;
    let [(engine, x_engine), (kernel, x_kernel), (floor, x_floor)] = [engine, kernel, floor];
    let [(hand, x_hand), (opaque, _), (called, x_called)] = [hand, opaque, called];
    let max_diff = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    println!("1. ddv_actuator RK4 12 kHz, 8 s sweep_large");
    println!(
        "   hand-written {:.1} ms, engine {:.1} ms: ratio engine/hand {:.2} (target <= 1.5)",
        hand * 1e3,
        engine * 1e3,
        engine / hand
    );
    println!(
        "   engine with its generated kernel {:.1} ms: ratio kernel/hand {:.2} (target <= 1.5), \
         {:.0}x real time; max |x_kernel - x_engine| = {:.1e} m",
        kernel * 1e3,
        kernel / hand,
        8.0 / kernel,
        max_diff(&x_kernel, &x_engine)
    );
    println!(
        "   engine faster than real time: {:.0}x (target >= 150); max |x_engine - x_hand| = {:.2e} m",
        8.0 / engine,
        max_diff(&x_engine, &x_hand)
    );
    println!("   where the ratio goes, the same equations each time (ratio to hand-written):");
    println!(
        "     parameters known only at run time, as the engine's are: {:.1} ms ({:.2})",
        opaque * 1e3,
        opaque / hand
    );
    println!(
        "     behind a function call, as a model is to its solver: {:.1} ms ({:.2})",
        called * 1e3,
        called / hand
    );
    println!(
        "     as the engine's kernel, in its driver and stepper: {:.1} ms ({:.2})",
        floor * 1e3,
        floor / hand
    );
    println!(
        "     the model's blocks in place of the equations (generated kernel): {:.1} ms ({:.2})",
        kernel * 1e3,
        kernel / hand
    );
    println!(
        "     (max |x - x_engine|: called {:.1e} m, as the kernel {:.1e} m)",
        max_diff(&x_called, &x_engine),
        max_diff(&x_floor, &x_engine)
    );
}

fn bench_stiff_six_experiments() {
    let model = ddv();
    let reg = servoscope_blocks::registry();
    let exps = reference_experiments();
    let sim = model.diagram.simulation.clone();
    let total_sim: f64 = exps.iter().map(|e| e.table.time[e.table.len() - 1]).sum();
    let t = best_of(3, || {
        for e in &exps {
            let mut c = model.compile(&reg, &Scope::new()).unwrap();
            run_compiled(&mut c, &e.table, &sim, &[], &mut |_| true).unwrap();
        }
    });
    let with_kernel = best_of(3, || {
        for e in &exps {
            let mut c = model.compile(&reg, &Scope::new()).unwrap();
            c.attach_kernel(Box::new(ddv_kernel::DdvActuator)).unwrap();
            run_compiled(&mut c, &e.table, &sim, &[], &mut |_| true).unwrap();
        }
    });
    println!("2. ddv_actuator, default stiff solver, six reference experiments ({total_sim:.1} s simulated)");
    println!(
        "   {:.3} s in total (target < 0.2 s), {:.0}x faster than real time; with the generated \
         kernel {:.3} s (ratio to interpreted {:.2})",
        t,
        total_sim / t,
        with_kernel,
        with_kernel / t
    );
}

fn model(file: &str) -> Model {
    Model::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("models")
            .join(file),
    )
    .unwrap()
}

/// Runs `model` from 0 to `t_end` with `sim`, `x_cmd` (if the model has inputs) from
/// `cmd`, outputs every millisecond, on `kernel` if given; returns the wall time and the
/// `x` channel.
fn timed_run(
    model: &Model,
    sim: &servoscope_engine::diagram::Simulation,
    t_end: f64,
    cmd: Option<Series>,
    kernel: Option<&dyn Fn() -> Box<dyn Kernel>>,
) -> (f64, Vec<f64>) {
    let reg = servoscope_blocks::registry();
    let mut x = Vec::new();
    let wall = best_of(3, || {
        let mut c = model.compile(&reg, &Scope::new()).unwrap();
        if let Some(kernel) = kernel {
            c.attach_kernel(kernel()).unwrap();
        }
        let mut inputs = servoscope_engine::Inputs::none(&c);
        if let Some(cmd) = &cmd {
            inputs.series[0] = Some(cmd.clone());
        }
        let spec = servoscope_engine::RunSpec {
            t_start: 0.0,
            t_end,
            output_times: Some(
                (0..=(t_end * 1e3).round() as usize)
                    .map(|i| i as f64 * 1e-3)
                    .collect(),
            ),
            ..Default::default()
        };
        let tr =
            servoscope_engine::simulate(&mut c, sim, &mut inputs, &spec, &mut |_| true).unwrap();
        x = tr.channel("x").unwrap().to_vec();
    });
    (wall, x)
}

fn bench_tandem_m5() {
    let m = model("fbw_tandem_dirito_m5.ron");
    let mut sim = m.diagram.simulation.clone();
    sim.solver = "rk4".into();
    sim.dt = Some(1.0 / 12000.0);
    // 5 % of the +-20 mm stroke at 2 Hz, as in the paper's frequency responses.
    let t_end = 4.0;
    let t: Vec<f64> = (0..=8000).map(|i| i as f64 * 5e-4).collect();
    let v = t
        .iter()
        .map(|t| 1e-3 * (std::f64::consts::TAU * 2.0 * t).sin())
        .collect();
    let cmd = Series::new(t, v);
    let (wall, x) = timed_run(&m, &sim, t_end, Some(cmd.clone()), None);
    let kernel = || Box::new(tandem_kernel::FbwTandemDiritoM5) as Box<dyn Kernel>;
    let (wall_kernel, x_kernel) = timed_run(&m, &sim, t_end, Some(cmd), Some(&kernel));
    let amp = x[x.len() / 2..].iter().fold(0.0f64, |a, v| a.max(v.abs()));
    println!("3. Di Rito tandem Model 5 (all effects), RK4 12 kHz, {t_end} s at 2 Hz, 5 % stroke");
    println!(
        "   {:.1} ms: {:.0}x faster than real time (target >= 50); ram amplitude {:.3} mm",
        wall * 1e3,
        t_end / wall,
        amp * 1e3
    );
    println!(
        "   with its generated kernel {:.1} ms: {:.0}x real time (ratio to interpreted {:.2}); \
         same answer: {}",
        wall_kernel * 1e3,
        t_end / wall_kernel,
        wall_kernel / wall,
        x == x_kernel
    );
}

/// NRMSE of `b` against `a` over the range of `a`.
fn nrmse(a: &[f64], b: &[f64]) -> f64 {
    let (lo, hi) = a
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(*v), h.max(*v)));
    let se: f64 = a.iter().zip(b).map(|(a, b)| (a - b).powi(2)).sum();
    (se / a.len() as f64).sqrt() / (hi - lo)
}

fn bench_hopsan() {
    // Hopsan's 1e-4 s run against our converged answer (tests/hopsan.rs): 0.72 % NRMSE.
    const HOPSAN_1E4_ERROR: f64 = 0.0072;
    let m = model("position_servo_hopsan.ron");
    let mut sim = m.diagram.simulation.clone();
    let t_end = sim.t_end;
    sim.rtol = 1e-9;
    sim.atol = 1e-9;
    let (t_conv, converged) = timed_run(&m, &sim, t_end, None, None);
    println!("4. Hopsan Position Servo, {t_end} s: time to Hopsan's 1e-4 s accuracy ({:.2} % NRMSE against the converged answer, which took {:.1} ms)", HOPSAN_1E4_ERROR * 100.0, t_conv * 1e3);
    for tol in [1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 1e-6] {
        sim.rtol = tol;
        sim.atol = tol;
        let (wall, x) = timed_run(&m, &sim, t_end, None, None);
        let e = nrmse(&converged, &x);
        if e <= HOPSAN_1E4_ERROR {
            println!(
                "   stiff solver at rtol = atol = {tol:e}: {:.3} % in {:.2} ms; Hopsan reports 15-20 ms for its 1e-4 s run: ratio ours/Hopsan {:.2}-{:.2}",
                e * 100.0,
                wall * 1e3,
                wall / 20e-3,
                wall / 15e-3
            );
            return;
        }
    }
    println!("   no tolerance down to 1e-6 reached it");
}

/// A model of `n` independent reference actuators, each a subsystem instance.
fn many(n: usize) -> Model {
    let base = ddv().diagram;
    let mut d = Diagram {
        name: format!("{n} actuators"),
        parameters: base.parameters.clone(),
        simulation: base.simulation.clone(),
        ..Diagram::default()
    };
    let mut inner = base.clone();
    inner.parameters.clear();
    let inline = Box::new(Diagram {
        parameters: base.parameters.clone(),
        ..inner
    });
    for i in 0..n {
        let mut b = BlockDef::new("subsystem");
        b.inline = Some(inline.clone());
        d.blocks.insert(format!("act{i}"), b);
        d.blocks.insert(
            format!("cmd{i}"),
            BlockDef::new("step")
                .with("t0", 0.01)
                .with("after", 1e-3)
                .with("quantity", "position"),
        );
        d.blocks.insert(
            format!("load{i}"),
            BlockDef::new("constant").with("quantity", "force"),
        );
        d.wires
            .push(Wire::new(&format!("cmd{i}.y"), &[&format!("act{i}.x_cmd")]));
        d.wires.push(Wire::new(
            &format!("load{i}.y"),
            &[&format!("act{i}.f_load")],
        ));
    }
    Model::from_diagram(d)
}

fn bench_scaling() {
    let reg = servoscope_blocks::registry();
    println!("5a. scaling: one model of N independent actuators, stiff solver, 0.2 s step");
    let mut per1 = 0.0;
    for n in [1usize, 10, 100] {
        let m = many(n);
        let sim = m.diagram.simulation.clone();
        let t = best_of(if n == 100 { 1 } else { 3 }, || {
            let mut c = m.compile(&reg, &Scope::new()).unwrap();
            let spec = servoscope_engine::RunSpec {
                t_start: 0.0,
                t_end: 0.2,
                ..Default::default()
            };
            let mut inputs = servoscope_engine::Inputs::none(&c);
            servoscope_engine::simulate(&mut c, &sim, &mut inputs, &spec, &mut |_| true).unwrap();
        });
        let per = t / n as f64;
        if n == 1 {
            per1 = per;
        }
        println!("   N = {n:>3}: {:.1} ms, per actuator {:.2} ms, ratio to N = 1: {:.2} (target within 1.2)", t * 1e3, per * 1e3, per / per1);
    }
    let m = many(1250); // 10 blocks each (8 in the actuator): 12 500 blocks
    let t = best_of(1, || {
        let c = m.compile(&reg, &Scope::new()).unwrap();
        assert!(c.blocks().len() >= 10_000);
    });
    let (c, peak) = peak_memory::peak_growth(|| m.compile(&reg, &Scope::new()).unwrap());
    println!(
        "5b. compiling a model of over 10 000 blocks ({} blocks, {} states): {:.3} s (target < 1 s), \
         at most {:.1} MB of heap while compiling (target < 200 MB)",
        c.blocks().len(),
        c.n_states(),
        t,
        peak as f64 / 1e6
    );
}

fn bench_diagnose() {
    let dir = std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/cases/p5_overlap"
    ));
    if !dir.exists() {
        println!("6. diagnose: skipped ({} absent)", dir.display());
        return;
    }
    let model = ddv();
    let reg = servoscope_blocks::registry();
    let exps: Vec<Experiment> = REFERENCE_EXPERIMENTS
        .iter()
        .map(|n| Experiment::from_file(&dir.join(format!("{n}.csv")), &[]).unwrap())
        .collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let t = Instant::now();
        let d = pool.install(|| {
            servoscope_analysis::diagnose(
                &model,
                &reg,
                &servoscope_blocks::effects::catalog(),
                &exps,
                &model.diagram.simulation,
                &Default::default(),
                &|_| {},
            )
            .unwrap()
        });
        (t.elapsed().as_secs_f64(), d.verdict)
    };
    let (t2, v2) = run(2);
    let (t1, v1) = run(1);
    println!("6. diagnose p5_overlap, whole catalog: 2 threads {t2:.1} s (target < 60 s), 1 thread {t1:.1} s: speed-up {:.2}; verdicts {v2} / {v1}", t1 / t2);
}

/// A Monte Carlo study of the reference actuator's 1 mm step response (0.2 s at 1 kHz):
/// beta normal(1.2e9, 5 %), Cd uniform(0.6, 0.7).
fn monte_carlo(n: usize) -> servoscope_analysis::sweep::Plan {
    use servoscope_analysis::sweep::{samples, Dist, Plan};
    let dists = [
        (
            "beta".to_string(),
            Dist::parse("beta=normal(1.2e9,5%)").unwrap().1,
        ),
        (
            "Cd".to_string(),
            Dist::parse("Cd=uniform(0.6,0.7)").unwrap().1,
        ),
    ];
    Plan {
        inputs: Default::default(),
        parameters: dists.iter().map(|(k, _)| k.clone()).collect(),
        runs: samples(n, 1, &dists),
    }
}

fn bench_sweep() {
    use servoscope_analysis::io::Table;
    use servoscope_analysis::shard::Shard;
    use servoscope_analysis::sweep::Study;
    let model = ddv();
    let reg = servoscope_blocks::registry();
    let time: Vec<f64> = (0..=200).map(|k| k as f64 * 1e-3).collect();
    let step: Vec<f64> = time
        .iter()
        .map(|&t| if t >= 0.02 { 1e-3 } else { 0.0 })
        .collect();
    let table = Table::from_si(
        "step",
        time,
        [("x_cmd".to_string(), step)].into_iter().collect(),
    );
    let exps = [Experiment::new("step", table)];
    let sim = model.diagram.simulation.clone();
    let run = |n: usize, threads: usize| {
        let plan = monte_carlo(n);
        let study = Study {
            plan: &plan,
            model: &model,
            registry: &reg,
            experiments: &exps,
            sim: &sim,
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let t = Instant::now();
        let rows = pool.install(|| study.run(Shard::WHOLE, None, &|| {}).unwrap().rows.len());
        assert_eq!(rows, n);
        t.elapsed().as_secs_f64()
    };
    // Best of three, the thread counts taking turns: the runs are short (under a
    // millisecond each), so one measurement moves with the machine.
    let best = |n: usize, threads: usize| {
        (0..3)
            .map(|_| run(n, threads))
            .fold(f64::INFINITY, f64::min)
    };
    let per_run: Vec<(usize, f64)> = [10, 100, 1000]
        .iter()
        .map(|&n| (n, best(n, 2) / n as f64))
        .collect();
    let (mut t1, mut t2) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..3 {
        t1 = t1.min(run(1000, 1));
        t2 = t2.min(run(1000, 2));
    }
    let flat: Vec<String> = per_run
        .iter()
        .map(|(n, c)| format!("N = {n}: {:.2} ms/run ({:.2})", 1e3 * c, c / per_run[0].1))
        .collect();
    println!(
        "7. Monte Carlo sweep, 1000 step responses: 2 threads {t2:.2} s, 1 thread {t1:.2} s: speed-up {:.2} (target >= 1.8); per run on 2 threads, ratio to N = 10: {}",
        t1 / t2,
        flat.join(", ")
    );
}

fn main() {
    let only: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let want = |k: &str| only.is_empty() || only.iter().any(|o| o == k);
    println!(
        "servoscope benchmarks ({} cores available)",
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    );
    if want("rk4") {
        bench_rk4_against_hand_written();
    }
    if want("stiff") {
        bench_stiff_six_experiments();
    }
    if want("tandem") {
        bench_tandem_m5();
    }
    if want("hopsan") {
        bench_hopsan();
    }
    if want("scaling") {
        bench_scaling();
    }
    if want("diagnose") {
        bench_diagnose();
    }
    if want("sweep") {
        bench_sweep();
    }
}
