//! Engine tests on small diagrams built from minimal test blocks (the real library
//! lives in the `blocks` crate, which the engine must not know).

use crate::block::{Block, BlockSpec, Built, Io};
use crate::compile::{compile, Source};
use crate::diagram::Simulation;
use crate::expr::Scope;
use crate::load::parse_diagram;
use crate::params::{ParamResult, Params};
use crate::registry::{BlockKind, Registry};
use crate::simulate::{simulate, Inputs, RunSpec};
use crate::units::Quantity::*;
use crate::{Compiled, Error, SimError, Trace};

struct Constant(f64);
impl Block for Constant {
    fn outputs(&self, _: &Io, y: &mut [f64]) {
        y[0] = self.0;
    }
}
fn constant(p: &Params) -> ParamResult<Built> {
    let q = crate::units::Quantity::from_name(&p.text("quantity", "signal", "")?).unwrap();
    Ok(Built::new(
        BlockSpec::new().output("y", q, ""),
        Constant(p.number("value", 0.0, "1", "")?),
    ))
}

struct Gain(f64);
impl Block for Gain {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = self.0 * io.u[0];
    }
}
fn gain(p: &Params) -> ParamResult<Built> {
    Ok(Built::new(
        BlockSpec::new()
            .input("u", Signal, "")
            .output("y", Signal, ""),
        Gain(p.number("k", 1.0, "1", "")?),
    ))
}

struct Sub;
impl Block for Sub {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.u[0] - io.u[1];
    }
}
fn sub(_: &Params) -> ParamResult<Built> {
    Ok(Built::new(
        BlockSpec::new()
            .input("a", Signal, "")
            .input("b", Signal, "")
            .output("y", Signal, ""),
        Sub,
    ))
}

/// dx/dt = u, y = x.
struct Integrator;
impl Block for Integrator {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.x[0];
    }
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        dx[0] = io.u[0];
    }
}
fn integrator(_: &Params) -> ParamResult<Built> {
    Ok(Built::new(
        BlockSpec::new()
            .input_lagged("u", Signal, "")
            .output("y", Signal, "")
            .state("x", Signal),
        Integrator,
    ))
}

/// Turbulent orifice q = cd A sqrt(2/rho) dp / (dp^2 + dp_tr^2)^(1/4).
struct Orifice(f64);
impl Block for Orifice {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let dp = io.u[0] - io.u[1];
        y[0] = 0.67 * self.0 * (2.0f64 / 850.0).sqrt() * dp / (dp * dp + 1e6).powf(0.25);
    }
}
fn orifice(p: &Params) -> ParamResult<Built> {
    Ok(Built::new(
        BlockSpec::new()
            .input("p1", Pressure, "")
            .input("p2", Pressure, "")
            .output("q", Flow, ""),
        Orifice(p.positive("area", 1e-6, "m^2", "")?),
    ))
}

/// Massless node: p such that q_in - q_out = 0.
struct Node;
impl Block for Node {
    fn outputs(&self, _: &Io, _: &mut [f64]) {}
    fn residuals(&self, io: &Io, r: &mut [f64]) {
        r[0] = io.u[0] - io.u[1];
    }
}
fn node(_: &Params) -> ParamResult<Built> {
    Ok(Built::new(
        BlockSpec::new()
            .input("q_in", Flow, "")
            .input("q_out", Flow, "")
            .output("p", Pressure, "")
            .constraint(),
        Node,
    ))
}

/// Mass under a constant force with an inelastic end stop at x_max (`hold: 0` makes it
/// bounce off with zero speed and hit again at once: a Zeno stop).
struct StopMass {
    force: f64,
    x_max: f64,
    hold: bool,
}
impl Block for StopMass {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.x[0];
    }
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let stuck = io.d[0] > 0.5;
        dx[0] = if stuck { 0.0 } else { io.x[1] };
        dx[1] = if stuck { 0.0 } else { self.force };
    }
    fn zero_crossings(&self, io: &Io, g: &mut [f64]) {
        g[0] = if io.d[0] > 0.5 {
            1.0
        } else {
            self.x_max - io.x[0]
        };
    }
    fn on_zero_crossing(&mut self, _k: usize, _t: f64, _u: &[f64], x: &mut [f64], d: &mut [f64]) {
        x[0] = self.x_max;
        x[1] = 0.0;
        d[0] = if self.hold { 1.0 } else { 0.0 };
    }
}
fn stop_mass(p: &Params) -> ParamResult<Built> {
    let b = StopMass {
        force: p.number("force", 1.0, "1", "")?,
        x_max: p.number("x_max", 1.0, "1", "")?,
        hold: p.number("hold", 1.0, "1", "")? != 0.0,
    };
    Ok(Built::new(
        BlockSpec::new()
            .output("x", Position, "")
            .state("x", Position)
            .state("v", Velocity)
            .discrete_states(1)
            .zero_crossings(1),
        b,
    ))
}

/// Relay with hysteresis: on above `on`, off below `off`; y = mode.
struct Relay {
    on: f64,
    off: f64,
    switches: std::sync::Arc<std::sync::Mutex<Vec<f64>>>,
}
impl Block for Relay {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.d[0];
    }
    fn zero_crossings(&self, io: &Io, g: &mut [f64]) {
        g[0] = if io.d[0] > 0.5 {
            io.u[0] - self.off
        } else {
            io.u[0] - self.on
        };
    }
    fn on_zero_crossing(&mut self, _k: usize, t: f64, _u: &[f64], _x: &mut [f64], d: &mut [f64]) {
        d[0] = 1.0 - d[0];
        self.switches.lock().unwrap().push(t);
    }
}

/// Discrete P controller: u_k = kp (r_k - y_k), held.
struct DiscreteP(f64);
impl Block for DiscreteP {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.d[0];
    }
    fn update(&mut self, _t: f64, u: &[f64], _x: &mut [f64], d: &mut [f64]) {
        d[0] = self.0 * (u[0] - u[1]);
    }
}
fn discrete_p(p: &Params) -> ParamResult<Built> {
    let spec = BlockSpec::new()
        .input("r", Signal, "")
        .input("y", Signal, "")
        .output("u", Signal, "")
        .discrete_states(1)
        .sampled(p.positive("period", 1e-3, "s", "")?);
    Ok(Built::new(spec, DiscreteP(p.number("kp", 1.0, "1", "")?)))
}

/// y = the largest input of the accepted steps so far (from 0), updated every step.
struct RunningMax;
impl Block for RunningMax {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.d[0];
    }
    fn update(&mut self, _t: f64, u: &[f64], _x: &mut [f64], d: &mut [f64]) {
        d[0] = d[0].max(u[0]);
    }
}
fn running_max(_: &Params) -> ParamResult<Built> {
    let spec = BlockSpec::new()
        .input_lagged("u", Signal, "")
        .output("y", Signal, "")
        .discrete_states(1)
        .every_step();
    Ok(Built::new(spec, RunningMax))
}

fn registry() -> Registry {
    let mut r = Registry::new();
    let kinds: [(&'static str, crate::registry::BuildFn); 9] = [
        ("constant", constant),
        ("gain", gain),
        ("sub", sub),
        ("integrator", integrator),
        ("orifice", orifice),
        ("node", node),
        ("stop_mass", stop_mass),
        ("discrete_p", discrete_p),
        ("running_max", running_max),
    ];
    for (name, build) in kinds {
        r.add(BlockKind {
            name,
            category: "test",
            summary: "",
            build,
        });
    }
    r
}

fn model(text: &str) -> Result<Compiled, Error> {
    let d = parse_diagram(text, "test.ron")?;
    compile(
        &d,
        &registry(),
        &Source {
            path: Some("test.ron".into()),
            text: text.into(),
        },
        &Scope::new(),
    )
}

fn run(m: &mut Compiled, solver: &str, dt: Option<f64>, t_end: f64) -> Trace {
    run_result(m, solver, dt, t_end).unwrap()
}

fn run_result(m: &mut Compiled, solver: &str, dt: Option<f64>, t_end: f64) -> Result<Trace, Error> {
    let sim = Simulation {
        solver: solver.into(),
        dt,
        rtol: 1e-8,
        atol: 1e-8,
        ..Simulation::default()
    };
    let spec = RunSpec {
        t_start: 0.0,
        t_end,
        ..RunSpec::default()
    };
    let mut inputs = Inputs::none(m);
    simulate(m, &sim, &mut inputs, &spec, &mut |_| true)
}

#[test]
fn two_orifices_in_series_match_the_closed_form_middle_pressure() {
    let m = model(
        r#"(blocks: {
            "hi": (kind: "constant", params: {"value": 1e7, "quantity": "pressure"}),
            "lo": (kind: "constant", params: {"value": 2e5, "quantity": "pressure"}),
            "o1": (kind: "orifice", params: {"area": 1e-6}),
            "o2": (kind: "orifice", params: {"area": 2e-6}),
            "mid": (kind: "node"),
        },
        wires: [
            (from: "hi.y", to: ["o1.p1"]), (from: "mid.p", to: ["o1.p2", "o2.p1"]),
            (from: "lo.y", to: ["o2.p2"]), (from: "o1.q", to: ["mid.q_in"]), (from: "o2.q", to: ["mid.q_out"]),
        ],
        outports: [(name: "p", from: "mid.p"), (name: "q", from: "o1.q")])"#,
    );
    let mut m = m.unwrap();
    assert_eq!(m.loop_descriptions().len(), 1, "one algebraic loop");
    let x = m.initial_state();
    m.eval_outputs(0.0, &x).unwrap();
    let (a1, a2, p1, p2) = (1e-6f64, 2e-6f64, 1e7, 2e5);
    let pm = (a1 * a1 * p1 + a2 * a2 * p2) / (a1 * a1 + a2 * a2);
    let p = m.signal(m.outputs()[0].slot);
    assert!(
        (p - pm).abs() < 1.0,
        "middle pressure {p} vs closed form {pm}"
    );
    let q = m.signal(m.outputs()[1].slot);
    let q_exact = 0.67 * a1 * (2.0 * (p1 - pm) / 850.0).sqrt();
    assert!(
        (q - q_exact).abs() < 1e-6 * q_exact,
        "flow {q} vs {q_exact}"
    );
}

#[test]
fn a_feedthrough_loop_without_states_is_torn_and_solved() {
    // y = 3 - 4 y  =>  y = 0.6
    let mut m = model(
        r#"(blocks: {"c": (kind: "constant", params: {"value": 3.0}), "s": (kind: "sub"), "k": (kind: "gain", params: {"k": 4.0})},
        wires: [(from: "c.y", to: ["s.a"]), (from: "s.y", to: ["k.u"]), (from: "k.y", to: ["s.b"])],
        outports: [(name: "y", from: "s.y")])"#,
    )
    .unwrap();
    assert_eq!(m.loop_descriptions().len(), 1);
    m.eval_outputs(0.0, &[]).unwrap();
    assert!((m.signal(m.outputs()[0].slot) - 0.6).abs() < 1e-9);
}

#[test]
fn generated_kernels_refuse_an_algebraic_loop() {
    struct Nothing;
    impl crate::kernel::Kernel for Nothing {
        fn plan(&self) -> &'static str {
            ""
        }
        fn eval(
            &self,
            _: &crate::kernel::Blocks,
            _: f64,
            _: &[f64],
            _: &[f64],
            _: &mut [f64],
            _: &mut [f64],
        ) {
        }
        fn crossings(
            &self,
            _: &crate::kernel::Blocks,
            _: f64,
            _: &[f64],
            _: &[f64],
            _: &[f64],
            _: &mut [f64],
        ) {
        }
    }
    let mut m = model(
        r#"(blocks: {"c": (kind: "constant", params: {"value": 3.0}), "s": (kind: "sub"), "k": (kind: "gain", params: {"k": 4.0})},
        wires: [(from: "c.y", to: ["s.a"]), (from: "s.y", to: ["k.u"]), (from: "k.y", to: ["s.b"])],
        outports: [(name: "y", from: "s.y")])"#,
    )
    .unwrap();
    let err = crate::codegen::kernel_source(&m, "loop", "test.ron")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("codegen: generated kernels do not cover algebraic loops yet (loop: "),
        "{err}"
    );
    let err = m.attach_kernel(Box::new(Nothing)).unwrap_err().to_string();
    assert!(
        err.contains("generated kernels do not cover algebraic loops yet (loop: "),
        "{err}"
    );
    assert!(!m.has_kernel());
}

#[test]
fn end_stop_is_hit_at_the_analytic_time() {
    // x = F t^2 / 2 reaches 0.5 at t = 1 for F = 1
    let text = r#"(blocks: {"m": (kind: "stop_mass", params: {"force": 1.0, "x_max": 0.5})}, outports: [(name: "x", from: "m.x")])"#;
    for solver in ["stiff", "dopri5", "rk4"] {
        let mut m = model(text).unwrap();
        let tr = run(
            &mut m,
            solver,
            if solver == "rk4" { Some(1e-3) } else { None },
            2.0,
        );
        let x = tr.channel("x").unwrap();
        let t_hit = tr
            .time
            .iter()
            .zip(x)
            .find(|(_, &x)| x >= 0.5 - 1e-9)
            .map(|(t, _)| *t)
            .unwrap();
        assert!((t_hit - 1.0).abs() <= 1.5e-3, "{solver}: hit at {t_hit}");
        assert!(
            x.iter().all(|&v| v <= 0.5 + 1e-9),
            "{solver}: passed the stop"
        );
        assert!(
            (x[x.len() - 1] - 0.5).abs() < 1e-9,
            "{solver}: stays at the stop"
        );
    }
}

#[test]
fn a_crossing_that_fires_again_at_once_stops_the_run_naming_its_block() {
    let text = r#"(blocks: {"m": (kind: "stop_mass", params: {"force": 1.0, "x_max": 0.5, "hold": 0})}, outports: [(name: "x", from: "m.x")])"#;
    for solver in ["stiff", "dopri5", "rk4"] {
        let mut m = model(text).unwrap();
        let sim = Simulation {
            solver: solver.into(),
            dt: Some(1e-3),
            ..Simulation::default()
        };
        let spec = RunSpec {
            t_start: 0.0,
            t_end: 2.0,
            ..RunSpec::default()
        };
        let mut inputs = Inputs::none(&m);
        let err = simulate(&mut m, &sim, &mut inputs, &spec, &mut |_| true)
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("at t = 1.0000")
                && err.contains("zero crossing 0 of block 'm'")
                && err.contains("chattering"),
            "{solver}: {err}"
        );
    }
}

#[test]
fn independent_chains_are_separate_state_groups_and_the_stiff_solver_agrees() {
    // Two lags x' = c - k x fed by one constant (a shared source couples nothing), and
    // a third lag fed by the first: groups {a, c} and {b}.
    let text = r#"(blocks: {
        "c": (kind: "constant", params: {"value": 1.0}),
        "a": (kind: "integrator"), "a_sub": (kind: "sub"), "a_k": (kind: "gain", params: {"k": 1000.0}),
        "b": (kind: "integrator"), "b_sub": (kind: "sub"), "b_k": (kind: "gain", params: {"k": 2.0}),
        "d": (kind: "integrator"), "d_sub": (kind: "sub"), "d_k": (kind: "gain", params: {"k": 5.0}),
    },
    wires: [
        (from: "c.y", to: ["a_sub.a", "b_sub.a"]),
        (from: "a.y", to: ["a_sub.b", "d_sub.a"]), (from: "a_sub.y", to: ["a_k.u"]), (from: "a_k.y", to: ["a.u"]),
        (from: "b.y", to: ["b_sub.b"]), (from: "b_sub.y", to: ["b_k.u"]), (from: "b_k.y", to: ["b.u"]),
        (from: "d.y", to: ["d_sub.b"]), (from: "d_sub.y", to: ["d_k.u"]), (from: "d_k.y", to: ["d.u"]),
    ],
    outports: [(name: "a", from: "a.y"), (name: "b", from: "b.y"), (name: "d", from: "d.y")])"#;
    let m = model(text).unwrap();
    let names =
        |g: &[usize]| -> Vec<String> { g.iter().map(|&i| m.state_names()[i].clone()).collect() };
    let groups: Vec<Vec<String>> = m
        .independent_state_groups()
        .iter()
        .map(|g| names(g))
        .collect();
    assert_eq!(groups.len(), 2, "{groups:?}");
    assert!(
        groups.iter().any(|g| g.len() == 2
            && g.iter().any(|s| s.starts_with("a."))
            && g.iter().any(|s| s.starts_with("d."))),
        "{groups:?}"
    );
    // The stiff solver (block-diagonal Jacobian) against the closed forms:
    // a = 1 - e^-1000t, b = 1 - e^-2t, d' = 5 (a - d).
    let mut m = model(text).unwrap();
    let tr = run(&mut m, "stiff", None, 1.0);
    let at_end = |ch: &str| *tr.channel(ch).unwrap().last().unwrap();
    assert!((at_end("a") - 1.0).abs() < 1e-6);
    assert!(
        (at_end("b") - (1.0 - (-2.0f64).exp())).abs() < 1e-6,
        "{}",
        at_end("b")
    );
    // d = 1 - (1000 e^-5t - 5 e^-1000t) / 995
    let d = 1.0 - (1000.0 * (-5.0f64).exp() - 5.0 * (-1000.0f64).exp()) / 995.0;
    assert!((at_end("d") - d).abs() < 1e-6, "{} vs {d}", at_end("d"));
}

#[test]
fn discrete_controller_at_600_hz_in_a_continuous_loop_matches_the_exact_recursion() {
    // plant x' = u (integrator), u held: x_{k+1} = x_k + T kp (r - x_k), exactly.
    let text = r#"(blocks: {
            "r": (kind: "constant", params: {"value": 1.0}),
            "c": (kind: "discrete_p", params: {"kp": 50.0, "period": "1/600"}),
            "p": (kind: "integrator"),
        },
        wires: [(from: "r.y", to: ["c.r"]), (from: "c.u", to: ["p.u"]), (from: "p.y", to: ["c.y"])],
        outports: [(name: "x", from: "p.y")])"#;
    let mut m = model(text).unwrap();
    assert_eq!(m.sample_periods().len(), 1);
    let sim = Simulation {
        solver: "stiff".into(),
        rtol: 1e-9,
        atol: 1e-9,
        ..Simulation::default()
    };
    let times: Vec<f64> = (0..=60).map(|k| k as f64 / 600.0).collect();
    let spec = RunSpec {
        t_start: 0.0,
        t_end: 0.1,
        output_times: Some(times.clone()),
        ..RunSpec::default()
    };
    let mut inputs = Inputs::none(&m);
    let tr = simulate(&mut m, &sim, &mut inputs, &spec, &mut |_| true).unwrap();
    let (t_s, kp) = (1.0 / 600.0, 50.0);
    let mut xk = 0.0;
    for (k, &x) in tr.channel("x").unwrap().iter().enumerate() {
        assert!((x - xk).abs() < 1e-7, "sample {k}: {x} vs {xk}");
        xk += t_s * kp * (1.0 - xk);
    }
}

#[test]
fn relay_with_hysteresis_switches_at_its_thresholds() {
    let switches = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let log = switches.clone();
    let mut reg = registry();
    // the relay reads a ramp t (integrator of 1) and switches on at 0.3, off at 0.1 on the way down
    static LOG: std::sync::OnceLock<std::sync::Arc<std::sync::Mutex<Vec<f64>>>> =
        std::sync::OnceLock::new();
    LOG.set(log).ok();
    reg.add(BlockKind {
        name: "relay",
        category: "test",
        summary: "",
        build: |p| {
            let r = Relay {
                on: p.number("on", 0.3, "1", "")?,
                off: p.number("off", 0.1, "1", "")?,
                switches: LOG.get().unwrap().clone(),
            };
            Ok(Built::new(
                BlockSpec::new()
                    .input("u", Signal, "")
                    .output("y", Signal, "")
                    .discrete_states(1)
                    .zero_crossings(1),
                r,
            ))
        },
    });
    let text = r#"(inports: [(name: "u", quantity: signal)], blocks: {"r": (kind: "relay")},
        wires: [(from: "u", to: ["r.u"])], outports: [(name: "y", from: "r.y")])"#;
    let d = parse_diagram(text, "relay.ron").unwrap();
    let mut m = compile(&d, &reg, &Source::default(), &Scope::new()).unwrap();
    // triangle input: up to 0.5 at t = 0.5, down to -0.5 at t = 1.5
    let series = crate::simulate::Series::new(vec![0.0, 0.5, 1.5], vec![0.0, 0.5, -0.5]);
    let mut inputs = Inputs {
        series: vec![Some(series)],
    };
    let sim = Simulation {
        solver: "dopri5".into(),
        ..Simulation::default()
    };
    let spec = RunSpec {
        t_start: 0.0,
        t_end: 1.5,
        breakpoints: vec![0.5],
        ..RunSpec::default()
    };
    simulate(&mut m, &sim, &mut inputs, &spec, &mut |_| true).unwrap();
    let s = switches.lock().unwrap().clone();
    assert_eq!(s.len(), 2, "switched {s:?}");
    assert!((s[0] - 0.3).abs() < 1e-6, "on at u = 0.3: t = {}", s[0]);
    assert!(
        (s[1] - 0.9).abs() < 1e-6,
        "off at u = 0.1 going down: t = {}",
        s[1]
    );
}

#[test]
fn integrator_of_a_constant_is_a_ramp_on_every_solver() {
    let text = r#"(blocks: {"c": (kind: "constant", params: {"value": 2.0}), "i": (kind: "integrator")},
        wires: [(from: "c.y", to: ["i.u"])], outports: [(name: "y", from: "i.y")])"#;
    for solver in crate::solver::SOLVER_NAMES {
        let mut m = model(text).unwrap();
        let tr = run(&mut m, solver, Some(1e-2), 1.0);
        let y = tr.channel("y").unwrap();
        assert!(
            (y[y.len() - 1] - 2.0).abs() < 1e-9,
            "{solver}: {}",
            y[y.len() - 1]
        );
    }
}

fn compile_err(text: &str) -> String {
    match model(text) {
        Ok(_) => panic!("expected a compile error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn structural_errors_name_the_block_and_port() {
    let e = compile_err(r#"(blocks: {"o": (kind: "orifce")})"#);
    assert!(
        e.contains("unknown block type 'orifce'") && e.contains("did you mean 'orifice'"),
        "{e}"
    );
    let e = compile_err(r#"(blocks: {"o": (kind: "orifice", params: {"aera": 1e-6})})"#);
    assert!(
        e.contains("unknown parameter 'aera'") && e.contains("did you mean 'area'"),
        "{e}"
    );
    let e = compile_err(r#"(blocks: {"o": (kind: "orifice", params: {"area": -1.0})})"#);
    assert!(
        e.contains("block 'o' (orifice), parameter 'area': must be > 0"),
        "{e}"
    );
    let e = compile_err(
        r#"(blocks: {"o": (kind: "orifice"), "c": (kind: "constant", params: {"quantity": "pressure"})}, wires: [(from: "c.y", to: ["o.p1"])])"#,
    );
    assert!(
        e.contains("block 'o' (orifice): input 'p2'") && e.contains("not connected"),
        "{e}"
    );
    let e = compile_err(
        r#"(blocks: {"o": (kind: "orifice"), "g": (kind: "gain")}, wires: [(from: "o.q", to: ["g.u"])])"#,
    );
    assert!(
        e.contains("wire from 'o.q' (flow [m^3/s]) to 'g.u' (signal [1]): quantities differ"),
        "{e}"
    );
    let e = compile_err(
        r#"(blocks: {"o": (kind: "orifice"), "g": (kind: "gain")}, wires: [(from: "g.y", to: ["o.p3"])])"#,
    );
    assert!(
        e.contains("has no input 'p3'") && e.contains("inputs: p1, p2"),
        "{e}"
    );
    let e = compile_err(r#"(blocks: {"g": (kind: "gain"), "g": (kind: "gain")})"#);
    assert!(e.contains("duplicate name 'g'"), "{e}");
    let e = compile_err("(\n  blocks: {\n    \"g\": (kind: \"gain\", params: {\"k\": \"kk*2\"}),\n  },\n  parameters: {\"k\": (value: 1.0)},\n)");
    assert!(
        e.starts_with("test.ron:3:")
            && e.contains("unknown parameter 'kk'")
            && e.contains("did you mean 'k'"),
        "{e}"
    );
}

#[test]
fn subsystems_flatten_with_parameter_overrides() {
    let inner = r#"(parameters: {"k": (value: 2.0)}, inports: [(name: "u", quantity: signal)],
        outports: [(name: "y", from: "g.y")], blocks: {"g": (kind: "gain", params: {"k": "k"})},
        wires: [(from: "u", to: ["g.u"])])"#;
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("inner.ron"), inner).unwrap();
    let outer = r#"(parameters: {"kk": (value: 5.0)}, blocks: {"c": (kind: "constant", params: {"value": 3.0}),
        "a": (kind: "subsystem", file: "inner.ron", params: {"k": "kk"}),
        "b": (kind: "subsystem", file: "inner.ron")},
        wires: [(from: "c.y", to: ["a.u", "b.u"])], outports: [(name: "ya", from: "a.y"), (name: "yb", from: "b.y")])"#;
    let path = dir.path().join("outer.ron");
    std::fs::write(&path, outer).unwrap();
    let d = crate::load::load_diagram(&path).unwrap();
    let mut m = compile(&d, &registry(), &Source::file(&path), &Scope::new()).unwrap();
    m.eval_outputs(0.0, &[]).unwrap();
    assert_eq!(m.signal(m.outputs()[0].slot), 15.0);
    assert_eq!(m.signal(m.outputs()[1].slot), 6.0);
    assert!(m.blocks().iter().any(|b| b.path == "a/g"));
    // a file that includes itself
    let selfish = r#"(blocks: {"me": (kind: "subsystem", file: "self.ron")})"#;
    let p = dir.path().join("self.ron");
    std::fs::write(&p, selfish).unwrap();
    let d = crate::load::load_diagram(&p).unwrap();
    let e = compile(&d, &registry(), &Source::file(&p), &Scope::new())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("includes itself"), "{e}");
    let missing = r#"(blocks: {"x": (kind: "subsystem", file: "nope.ron")})"#;
    let e = compile(
        &parse_diagram(missing, "m.ron").unwrap(),
        &registry(),
        &Source {
            path: Some(dir.path().join("m.ron")),
            text: missing.into(),
        },
        &Scope::new(),
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("nope.ron") && e.contains("not found"), "{e}");
}

#[test]
fn outputs_are_evaluated_again_when_an_input_or_the_state_changes() {
    // y = 2 u + x: the engine skips re-evaluating the point it already holds, and only that.
    let mut m = model(
        r#"(inports: [(name: "u", quantity: signal)], blocks: {"g": (kind: "gain", params: {"k": 2.0}),
        "p": (kind: "integrator"), "s": (kind: "sub"), "n": (kind: "gain", params: {"k": -1.0})},
        wires: [(from: "u", to: ["g.u", "p.u"]), (from: "g.y", to: ["s.a"]), (from: "p.y", to: ["n.u"]),
            (from: "n.y", to: ["s.b"])],
        outports: [(name: "y", from: "s.y")])"#,
    )
    .unwrap();
    let y = |m: &Compiled| m.signal(m.outputs()[0].slot);
    m.set_input(0, 1.0);
    m.eval_outputs(0.0, &[0.5]).unwrap();
    assert_eq!(y(&m), 2.5);
    m.eval_outputs(0.0, &[0.5]).unwrap();
    assert_eq!(y(&m), 2.5);
    m.set_input(0, 3.0);
    m.eval_outputs(0.0, &[0.5]).unwrap();
    assert_eq!(y(&m), 6.5, "a new input value");
    m.eval_outputs(0.0, &[-0.5]).unwrap();
    assert_eq!(y(&m), 5.5, "a new state");
    let mut dx = [0.0];
    m.derivatives(0.0, &[-0.5], &mut dx).unwrap();
    assert_eq!((y(&m), dx[0]), (5.5, 3.0));
}

#[test]
fn an_every_step_update_that_changes_no_output_keeps_the_evaluation() {
    // x' = u, x(0) = 0; m = the running maximum of x.
    let mut m = model(
        r#"(inports: [(name: "u", quantity: signal)], blocks: {"p": (kind: "integrator"),
        "m": (kind: "running_max")}, wires: [(from: "u", to: ["p.u"]), (from: "p.y", to: ["m.u"])],
        outports: [(name: "m", from: "m.y")])"#,
    )
    .unwrap();
    let y = |m: &Compiled| m.signal(m.outputs()[0].slot);
    m.set_input(0, 1.0);
    m.eval_outputs(0.5, &[0.5]).unwrap();
    m.step_accepted(0.5, &mut [0.5]);
    assert!(!m.evaluated.valid, "the maximum rose from 0 to 0.5");
    m.eval_outputs(0.5, &[0.5]).unwrap();
    assert_eq!(y(&m), 0.5);
    m.eval_outputs(0.6, &[0.25]).unwrap();
    m.step_accepted(0.6, &mut [0.25]);
    assert!(m.evaluated.valid, "0.25 leaves the maximum at 0.5");
    m.eval_outputs(0.7, &[0.75]).unwrap();
    m.step_accepted(0.7, &mut [0.75]);
    assert!(!m.evaluated.valid, "0.75 raises it");
    m.eval_outputs(0.7, &[0.75]).unwrap();
    assert_eq!(y(&m), 0.75);
}

/// x' = c - k x (k > 0, a decaying lag) or x' = k x + c (k < 0 as given: growth).
fn lag(k: f64) -> Compiled {
    model(&format!(
        r#"(blocks: {{
            "c": (kind: "constant", params: {{"value": 1.0}}),
            "x": (kind: "integrator"), "s": (kind: "sub"), "k": (kind: "gain", params: {{"k": {k:?}}}),
        }},
        wires: [(from: "c.y", to: ["s.a"]), (from: "x.y", to: ["s.b"]), (from: "s.y", to: ["k.u"]), (from: "k.y", to: ["x.u"])],
        outports: [(name: "x", from: "x.y")])"#
    ))
    .unwrap()
}

#[test]
fn an_explicit_step_beyond_the_fastest_mode_is_refused_with_the_step_it_allows() {
    // x' = k (1 - x), λ = -k = -1e4: Euler is stable for h <= 2/k = 2e-4 s, RK4 for
    // h <= 2.785/k.
    let e = run_result(&mut lag(1e4), "euler", Some(1e-3), 1.0).unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("euler with a step of 1e-3 s is unstable"),
        "{text}"
    );
    assert!(
        text.contains("λ = -1.000e4 1/s (time constant 1.000e-4 s)"),
        "{text}"
    );
    assert!(text.contains("grows 9.000e0x per step"), "{text}");
    assert!(text.contains("a step of at most 2.000e-4 s"), "{text}");
    let text = run_result(&mut lag(1e4), "rk4", Some(1e-3), 1.0)
        .unwrap_err()
        .to_string();
    assert!(text.contains("a step of at most 2.785e-4 s"), "{text}");
    // Within the limit the run goes ahead and decays to the fixed point.
    let tr = run_result(&mut lag(1e4), "euler", Some(1e-4), 0.01).unwrap();
    assert!((tr.values[0].last().unwrap() - 1.0).abs() < 1e-12);
}

#[test]
fn an_explicit_run_that_grows_beyond_any_physical_size_stops() {
    // x' = 1 + x grows as e^t (the model's own growth, not the method's): no decaying
    // mode to blame, so the message says the model grows, at the time it passed 1e9.
    let e = run_result(&mut lag(-1.0), "rk4", Some(1e-2), 40.0).unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("the rk4 run with a step of 1e-2 s diverged"),
        "{text}"
    );
    assert!(text.contains("state 'x.x' reached"), "{text}");
    assert!(text.contains("the model itself grows"), "{text}");
    let SimError::Unstable { t, .. } = (match e {
        Error::Sim(s) => s,
        other => panic!("{other}"),
    }) else {
        panic!("not Unstable")
    };
    assert!((t - 1e9f64.ln()).abs() < 0.02, "stopped at {t}");
}
