//! The simulation driver: advances a [`Compiled`] model with a solver, stopping at
//! output times, input breakpoints and sample hits, and locating zero crossings.

use crate::compiled::{Compiled, OutSignal};
use crate::diagram::Simulation;
use crate::error::{Error, SimError};
use crate::solver::{self, OdeSystem, Tolerances};
use crate::trace::{RunStats, Trace};

/// A sampled input signal, read by linear interpolation and held beyond its ends.
#[derive(Clone, Debug)]
pub struct Series {
    pub t: Vec<f64>,
    pub v: Vec<f64>,
    cursor: usize,
    /// The last look-up (solvers ask for the same time several times per step).
    last: (f64, f64),
}

impl Series {
    pub fn new(t: Vec<f64>, v: Vec<f64>) -> Self {
        assert_eq!(t.len(), v.len(), "series time and values differ in length");
        Series {
            t,
            v,
            cursor: 0,
            last: (f64::NAN, 0.0),
        }
    }
    /// Value at `time` (the cursor makes nearby successive look-ups O(1)).
    #[inline]
    pub fn at(&mut self, time: f64) -> f64 {
        if time == self.last.0 {
            return self.last.1;
        }
        let v = self.interpolate(time);
        self.last = (time, v);
        v
    }

    fn interpolate(&mut self, time: f64) -> f64 {
        let n = self.t.len();
        if n == 0 {
            return 0.0;
        }
        if time <= self.t[0] {
            return self.v[0];
        }
        if time >= self.t[n - 1] {
            return self.v[n - 1];
        }
        let mut i = self.cursor.min(n - 2);
        while i > 0 && self.t[i] > time {
            i -= 1;
        }
        while i + 2 < n && self.t[i + 1] <= time {
            i += 1;
        }
        self.cursor = i;
        let (t0, t1) = (self.t[i], self.t[i + 1]);
        let w = (time - t0) / (t1 - t0);
        self.v[i] + w * (self.v[i + 1] - self.v[i])
    }
}

impl Series {
    /// Times where the slope changes by more than a third of the series' largest slope:
    /// steps and ramp corners, where a solver should stop. Smooth sampled signals (sines,
    /// chirps) have none.
    pub fn kinks(&self) -> Vec<f64> {
        let slopes: Vec<f64> = self
            .t
            .windows(2)
            .zip(self.v.windows(2))
            .map(|(t, v)| (v[1] - v[0]) / (t[1] - t[0]))
            .collect();
        let max = slopes.iter().fold(0.0f64, |m, s| m.max(s.abs()));
        if max == 0.0 {
            return Vec::new();
        }
        (1..slopes.len())
            .filter(|&k| (slopes[k] - slopes[k - 1]).abs() > max / 3.0)
            .map(|k| self.t[k])
            .collect()
    }
}

/// What drives the root inports: a series per inport, or `None` for its default.
#[derive(Clone, Debug, Default)]
pub struct Inputs {
    pub series: Vec<Option<Series>>,
}

impl Inputs {
    /// No data: every inport at its default.
    pub fn none(model: &Compiled) -> Self {
        Inputs {
            series: vec![None; model.inputs().len()],
        }
    }
}

/// The time span and sampling of one run.
#[derive(Clone, Debug, Default)]
pub struct RunSpec {
    pub t_start: f64,
    pub t_end: f64,
    /// Output times; `None` samples every `Simulation::output_dt`.
    pub output_times: Option<Vec<f64>>,
    /// Times where inputs have kinks; steps end on them.
    pub breakpoints: Vec<f64>,
    /// Extra signals to record (`block.port`).
    pub probes: Vec<String>,
}

struct System<'a> {
    model: &'a mut Compiled,
    inputs: &'a mut Inputs,
    /// The inports whose series change (the constant ones are set once).
    varying: Vec<usize>,
    rhs_evals: usize,
}

impl<'a> System<'a> {
    fn new(model: &'a mut Compiled, inputs: &'a mut Inputs) -> Self {
        let mut varying = Vec::new();
        for (k, series) in inputs.series.iter().enumerate() {
            let Some(s) = series else { continue };
            match s.v.first() {
                Some(&v0) if s.v.iter().all(|v| v.to_bits() == v0.to_bits()) => {
                    model.set_input(k, v0)
                }
                _ => varying.push(k),
            }
        }
        System {
            model,
            inputs,
            varying,
            rhs_evals: 0,
        }
    }

    #[inline(always)]
    fn set_inputs(&mut self, t: f64) {
        for &k in &self.varying {
            if let Some(s) = &mut self.inputs.series[k] {
                let v = s.at(t);
                self.model.set_input(k, v);
            }
        }
    }
    fn outputs_at(&mut self, t: f64, x: &[f64]) -> Result<(), SimError> {
        self.set_inputs(t);
        self.model.eval_outputs(t, x)
    }
}

impl OdeSystem for System<'_> {
    fn dim(&self) -> usize {
        self.model.n_states()
    }
    #[inline]
    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimError> {
        self.rhs_evals += 1;
        self.set_inputs(t);
        self.model.derivatives(t, x, dx)
    }
}

/// Cubic Hermite interpolation between two accepted points.
#[allow(clippy::too_many_arguments)]
pub(crate) fn hermite(
    t0: f64,
    x0: &[f64],
    f0: &[f64],
    t1: f64,
    x1: &[f64],
    f1: &[f64],
    t: f64,
    out: &mut [f64],
) {
    let h = t1 - t0;
    let s = if h > 0.0 { (t - t0) / h } else { 1.0 };
    let (s2, s3) = (s * s, s * s * s);
    let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
    let h10 = s3 - 2.0 * s2 + s;
    let h01 = -2.0 * s3 + 3.0 * s2;
    let h11 = s3 - s2;
    for i in 0..out.len() {
        out[i] = h00 * x0[i] + h10 * h * f0[i] + h01 * x1[i] + h11 * h * f1[i];
    }
}

/// Runs `model` over `spec` with the solver settings of `sim`. `progress` gets the
/// fraction done now and then and may return false to cancel.
pub fn simulate(
    model: &mut Compiled,
    sim: &Simulation,
    inputs: &mut Inputs,
    spec: &RunSpec,
    progress: &mut dyn FnMut(f64) -> bool,
) -> Result<Trace, Error> {
    let n = model.n_states();
    let fixed = !matches!(sim.solver.as_str(), "stiff" | "rodas4" | "dopri5");
    let h_max = match (fixed, sim.dt) {
        (true, Some(dt)) if dt > 0.0 => dt,
        (true, _) => {
            return Err(Error::Usage(format!(
                "solver '{}' needs a step: set simulation.dt or --dt",
                sim.solver
            )))
        }
        (false, Some(dt)) if dt > 0.0 => dt,
        (false, _) => f64::INFINITY,
    };
    let tol = Tolerances {
        rtol: sim.rtol,
        atol: model.state_scales().iter().map(|s| s * sim.atol).collect(),
        h_max,
        h_min: 1e-13,
    };
    let mut stepper = solver::by_name(&sim.solver, n.max(1), &tol).ok_or_else(|| {
        Error::Usage(format!(
            "unknown solver '{}' (solvers: {})",
            sim.solver,
            solver::SOLVER_NAMES.join(", ")
        ))
    })?;
    for (name, v) in [("rtol", sim.rtol), ("atol", sim.atol)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(Error::Usage(format!(
                "simulation.{name} must be a positive number, got {v}"
            )));
        }
    }
    if !(spec.t_start.is_finite() && spec.t_end.is_finite()) {
        return Err(Error::Usage(format!(
            "start and end time must be finite, got {} and {}",
            spec.t_start, spec.t_end
        )));
    }
    stepper.set_structure(&model.jacobian_structure());
    if spec.t_end.partial_cmp(&spec.t_start) != Some(std::cmp::Ordering::Greater) {
        return Err(Error::Usage(format!(
            "end time {} must be after start time {}",
            spec.t_end, spec.t_start
        )));
    }

    let mut channels: Vec<OutSignal> = model.outputs().to_vec();
    for p in &spec.probes {
        channels.push(model.probe(p).ok_or_else(|| {
            Error::Usage(format!(
                "no signal '{p}' to probe (signals look like block.port)"
            ))
        })?);
    }
    let out_times: Vec<f64> = match &spec.output_times {
        Some(ts) => ts
            .iter()
            .copied()
            .filter(|t| *t >= spec.t_start && *t <= spec.t_end)
            .collect(),
        None => {
            let k = ((spec.t_end - spec.t_start) / sim.output_dt).round();
            if !(sim.output_dt > 0.0 && k <= MAX_OUTPUT_SAMPLES) {
                return Err(Error::Usage(format!(
                    "simulation.output_dt = {:e} s over {} s gives too many output samples \
                     (at most {MAX_OUTPUT_SAMPLES:e}): raise output_dt or shorten t_end",
                    sim.output_dt,
                    spec.t_end - spec.t_start
                )));
            }
            let k = k.max(1.0) as usize;
            (0..=k)
                .map(|i| spec.t_start + (spec.t_end - spec.t_start) * i as f64 / k as f64)
                .collect()
        }
    };
    let mut trace = Trace {
        time: Vec::with_capacity(out_times.len()),
        names: channels.iter().map(|c| c.name.clone()).collect(),
        quantities: channels.iter().map(|c| c.quantity).collect(),
        values: vec![Vec::with_capacity(out_times.len()); channels.len()],
        stats: RunStats::default(),
        final_state: Vec::new(),
    };
    let mut breaks: Vec<f64> = spec
        .breakpoints
        .iter()
        .copied()
        .filter(|t| *t > spec.t_start && *t < spec.t_end)
        .collect();
    breaks.sort_by(f64::total_cmp);

    let rates: Vec<f64> = model.sample_periods();
    let mut next_hit: Vec<u64> = rates
        .iter()
        .map(|p| (spec.t_start / p - 1e-9).ceil().max(0.0) as u64)
        .collect();
    let mut hits = vec![false; rates.len()];
    let n_g = model.n_crossings();
    let (mut g0, mut g1, mut gm) = (vec![0.0; n_g], vec![0.0; n_g], vec![0.0; n_g]);
    let (mut x_prev, mut f0, mut f1, mut xm, mut x1) = (
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
    );
    let every_step = model.has_every_step();
    // Variable-step solvers do not stop at output times: outputs come from cubic Hermite
    // interpolation of the states between accepted steps.
    let interpolate = stepper.adaptive();
    let mut f_valid = false;
    // g1 holds the event functions at the current (t, x), nothing changed since.
    let mut g1_is_now = false;

    let mut x = model.initial_state();
    let mut t = spec.t_start;
    let mut sys = System::new(model, inputs);
    let mut stats = RunStats::default();
    let mut stalled_events = 0usize;
    let (mut oi, mut bi) = (0usize, 0usize);
    sys.outputs_at(t, &x)?;
    let mut last_report = t;
    let span = spec.t_end - spec.t_start;

    loop {
        // Sample hits due now.
        let mut any_hit = false;
        for r in 0..rates.len() {
            let th = next_hit[r] as f64 * rates[r];
            hits[r] = th <= t + 1e-12 * t.abs().max(1.0);
            if hits[r] {
                next_hit[r] += 1;
                any_hit = true;
            }
        }
        if any_hit {
            sys.set_inputs(t);
            sys.model.sample_hit(t, &mut x, &hits).map_err(Error::Sim)?;
            stepper.reset();
            f_valid = false;
        }
        if n_g > 0 {
            if g1_is_now && !any_hit {
                std::mem::swap(&mut g0, &mut g1);
            } else {
                sys.outputs_at(t, &x)?;
                sys.model.zero_crossings(t, &x, &mut g0);
            }
        }
        // Record outputs due now.
        while oi < out_times.len() && out_times[oi] <= t + 1e-12 * t.abs().max(1.0) {
            sys.outputs_at(t, &x)?;
            trace.time.push(out_times[oi]);
            for (c, ch) in channels.iter().enumerate() {
                trace.values[c].push(sys.model.signal(ch.slot));
            }
            oi += 1;
        }
        if t >= spec.t_end - 1e-12 * spec.t_end.abs().max(1.0) {
            break;
        }
        if t - last_report > 0.01 * span {
            last_report = t;
            if !progress((t - spec.t_start) / span) {
                return Err(SimError::Cancelled { t }.into());
            }
        }
        while bi < breaks.len() && breaks[bi] <= t + 1e-12 {
            bi += 1;
        }
        let mut target = spec.t_end;
        if oi < out_times.len() && !interpolate {
            target = target.min(out_times[oi]);
        }
        if bi < breaks.len() {
            target = target.min(breaks[bi]);
        }
        for r in 0..rates.len() {
            target = target.min(next_hit[r] as f64 * rates[r]);
        }

        // One accepted step.
        let t_prev = t;
        x_prev.copy_from_slice(&x);
        t = if n > 0 {
            stepper
                .step(&mut sys, t, &mut x, target)
                .map_err(|e| name_state(e, sys.model))?
        } else {
            target
        };
        stats.steps += 1;
        let mut crossed = false;
        if n_g > 0 {
            sys.outputs_at(t, &x)?;
            sys.model.zero_crossings(t, &x, &mut g1);
            crossed = (0..n_g).any(|k| (g0[k] < 0.0) != (g1[k] < 0.0));
        }
        if crossed || interpolate {
            if !f_valid {
                sys.rhs(t_prev, &x_prev, &mut f0)?;
            }
            sys.rhs(t, &x, &mut f1)?;
            x1.copy_from_slice(&x);
        }
        let mut t_event = t;
        if crossed {
            // Bisection on the interpolated states for the earliest sign change.
            let (mut a, mut b) = (t_prev, t);
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                hermite(t_prev, &x_prev, &f0, t, &x1, &f1, m, &mut xm);
                sys.outputs_at(m, &xm)?;
                sys.model.zero_crossings(m, &xm, &mut gm);
                if (0..n_g).any(|k| (g0[k] < 0.0) != (gm[k] < 0.0)) {
                    b = m;
                } else {
                    a = m;
                }
                if b - a <= 1e-12 * b.abs().max(1e-3) {
                    break;
                }
            }
            t_event = b;
            if t_event - t_prev <= STALLED_EVENT_SPAN * t_event.abs().max(1e-3) {
                stalled_events += 1;
                if stalled_events > MAX_STALLED_EVENTS {
                    return Err(chattering(sys.model, &g0, &g1, t_event).into());
                }
            } else {
                stalled_events = 0;
            }
        }
        if interpolate {
            while oi < out_times.len() && out_times[oi] <= t_event && out_times[oi] > t_prev {
                let to = out_times[oi];
                hermite(t_prev, &x_prev, &f0, t, &x1, &f1, to, &mut xm);
                sys.outputs_at(to, &xm)?;
                trace.time.push(to);
                for (c, ch) in channels.iter().enumerate() {
                    trace.values[c].push(sys.model.signal(ch.slot));
                }
                oi += 1;
            }
        }
        if crossed {
            hermite(t_prev, &x_prev, &f0, t, &x1, &f1, t_event, &mut x);
            t = t_event;
            sys.outputs_at(t, &x)?;
            sys.model.zero_crossings(t, &x, &mut gm);
            for k in 0..n_g {
                if (g0[k] < 0.0) != (gm[k] < 0.0) {
                    sys.model.handle_crossing(k, t, &mut x);
                }
            }
            stepper.reset();
            stats.events += 1;
            sys.outputs_at(t, &x)?;
            f_valid = false;
        } else {
            std::mem::swap(&mut f0, &mut f1);
            f_valid = interpolate;
        }
        g1_is_now = !crossed;
        if every_step {
            sys.outputs_at(t, &x)?;
            sys.model.step_accepted(t, &mut x);
            f_valid = false;
            g1_is_now = false;
        }
    }
    progress(1.0);
    stats.rhs_evals = sys.rhs_evals;
    trace.stats = stats;
    trace.final_state = x;
    Ok(trace)
}

/// The most output samples a run records (8 bytes each per channel).
const MAX_OUTPUT_SAMPLES: f64 = 5e7;

/// Events located at the very start of their step (within this fraction of the time;
/// a crossing function of order one resolves about sqrt(eps) in time) this many times in
/// a row mean a zero crossing that fires again at once (Zeno chattering): stop with an
/// error instead of crawling.
pub(crate) const MAX_STALLED_EVENTS: usize = 1000;
pub(crate) const STALLED_EVENT_SPAN: f64 = 1e-7;

/// The error for a crossing that keeps firing at `t`: names its block.
pub(crate) fn chattering(model: &Compiled, g0: &[f64], g1: &[f64], t: f64) -> SimError {
    let block = (0..g0.len())
        .find(|&k| (g0[k] < 0.0) != (g1[k] < 0.0))
        .and_then(|k| model.crossing_owner(k))
        .map(|(b, local)| format!("zero crossing {local} of block '{}'", model.info[b].path))
        .unwrap_or_else(|| "a zero crossing".into());
    SimError::Other {
        t,
        message: format!(
            "{block} fires again at the same instant {MAX_STALLED_EVENTS} times (chattering); \
             check that block's switching condition or add hysteresis"
        ),
    }
}

/// Replaces the solver's `#i` state index by the state's name.
pub(crate) fn name_state(e: SimError, model: &Compiled) -> Error {
    match e {
        SimError::StepTooSmall { t, h, state } => {
            let name = state
                .strip_prefix('#')
                .and_then(|i| i.parse::<usize>().ok())
                .and_then(|i| model.state_names().get(i).cloned())
                .unwrap_or(state);
            Error::Sim(SimError::StepTooSmall { t, h, state: name })
        }
        other => Error::Sim(other),
    }
}
