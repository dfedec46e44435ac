//! The simulation driver: advances a [`Compiled`] model with a solver, stopping at
//! output times, input breakpoints and sample hits, and locating zero crossings.

use crate::compiled::{Compiled, OutSignal};
use crate::diagram::Simulation;
use crate::error::{Error, SimError};
use crate::solver::{self, OdeSystem, Stepper, Tolerances};
use crate::stability::ExplicitGuard;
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

/// Runs `model` over `spec` with the solver settings of `sim`. `progress` gets the
/// fraction done now and then and may return false to cancel.
pub fn simulate(
    model: &mut Compiled,
    sim: &Simulation,
    inputs: &mut Inputs,
    spec: &RunSpec,
    progress: &mut dyn FnMut(f64) -> bool,
) -> Result<Trace, Error> {
    let mut stepper = stepper(model, sim)?;
    check_span(spec)?;
    stepper.set_structure(&model.jacobian_structure());
    let channels = channels(model, spec)?;
    let out_times = output_times(sim, spec)?;
    let guard = stepper.stability_polynomial().map(|poly| ExplicitGuard {
        solver: stepper.name(),
        poly,
        h: sim.dt.unwrap_or(f64::NAN),
    });
    let mut driver = Driver::new(model, inputs, stepper, spec, channels, out_times);
    driver.guard = guard;
    driver.run(progress)
}

/// The solver `sim` names, with its tolerances and step bounds.
fn stepper(model: &Compiled, sim: &Simulation) -> Result<Box<dyn Stepper>, Error> {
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
    let stepper = solver::by_name(&sim.solver, model.n_states().max(1), &tol).ok_or_else(|| {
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
    Ok(stepper)
}

/// The run's start and end: finite, the end after the start.
fn check_span(spec: &RunSpec) -> Result<(), Error> {
    if !(spec.t_start.is_finite() && spec.t_end.is_finite()) {
        return Err(Error::Usage(format!(
            "start and end time must be finite, got {} and {}",
            spec.t_start, spec.t_end
        )));
    }
    if spec.t_end.partial_cmp(&spec.t_start) != Some(std::cmp::Ordering::Greater) {
        return Err(Error::Usage(format!(
            "end time {} must be after start time {}",
            spec.t_end, spec.t_start
        )));
    }
    Ok(())
}

/// The recorded signals: the outports, then the probes.
fn channels(model: &Compiled, spec: &RunSpec) -> Result<Vec<OutSignal>, Error> {
    let mut channels: Vec<OutSignal> = model.outputs().to_vec();
    for p in &spec.probes {
        channels.push(model.probe(p).ok_or_else(|| {
            Error::Usage(format!(
                "no signal '{p}' to probe (signals look like block.port)"
            ))
        })?);
    }
    Ok(channels)
}

/// The output times inside the span: the given ones, else every `sim.output_dt`.
fn output_times(sim: &Simulation, spec: &RunSpec) -> Result<Vec<f64>, Error> {
    Ok(match &spec.output_times {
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
    })
}

/// The last accepted step as a cubic Hermite segment: both ends and the slopes there.
struct Segment {
    t0: f64,
    x0: Vec<f64>,
    f0: Vec<f64>,
    t1: f64,
    x1: Vec<f64>,
    f1: Vec<f64>,
}

impl Segment {
    /// The state at `t` by cubic Hermite interpolation, into `out`.
    fn at(&self, t: f64, out: &mut [f64]) {
        hermite(
            self.t0, &self.x0, &self.f0, self.t1, &self.x1, &self.f1, t, out,
        );
    }
}

/// Cubic Hermite interpolation between two accepted points (t0, x0, f0) and (t1, x1, f1).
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

/// One run in progress. Each pass of [`Driver::run`] fires the sample hits due now,
/// records the outputs due now, steps to the next stop, and if an event function
/// changed sign locates the crossing and applies it there.
struct Driver<'a> {
    sys: System<'a>,
    stepper: Box<dyn Stepper>,
    /// Variable-step solvers do not stop at output times: outputs come from cubic
    /// Hermite interpolation of the states between accepted steps.
    interpolate: bool,
    every_step: bool,
    t_start: f64,
    t_end: f64,
    /// Input kinks inside the span, sorted; steps end on them.
    breaks: Vec<f64>,
    /// The next breakpoint not yet passed.
    bi: usize,
    channels: Vec<OutSignal>,
    out_times: Vec<f64>,
    /// The next output time not yet recorded.
    oi: usize,
    trace: Trace,
    stats: RunStats,
    /// Sample periods; the index of each period's next hit; which ones hit now.
    rates: Vec<f64>,
    next_hit: Vec<u64>,
    hits: Vec<bool>,
    t: f64,
    x: Vec<f64>,
    seg: Segment,
    /// `seg.f0` holds the slope at the current (t, x).
    f_valid: bool,
    /// The event functions at the step's start, at its end, and at a trial time.
    g0: Vec<f64>,
    g1: Vec<f64>,
    gm: Vec<f64>,
    /// g1 holds the event functions at the current (t, x), nothing changed since.
    g1_is_now: bool,
    /// Scratch for interpolated states.
    xm: Vec<f64>,
    /// Events in a row located at the very start of their step.
    stalled_events: usize,
    last_report: f64,
    /// Set for fixed-step explicit solvers.
    guard: Option<ExplicitGuard>,
}

impl<'a> Driver<'a> {
    fn new(
        model: &'a mut Compiled,
        inputs: &'a mut Inputs,
        stepper: Box<dyn Stepper>,
        spec: &RunSpec,
        channels: Vec<OutSignal>,
        out_times: Vec<f64>,
    ) -> Self {
        let trace = Trace {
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
        let next_hit = rates
            .iter()
            .map(|p| (spec.t_start / p - 1e-9).ceil().max(0.0) as u64)
            .collect();
        let n = model.n_states();
        let n_g = model.n_crossings();
        let every_step = model.has_every_step();
        let x = model.initial_state();
        Driver {
            sys: System::new(model, inputs),
            interpolate: stepper.adaptive(),
            stepper,
            every_step,
            t_start: spec.t_start,
            t_end: spec.t_end,
            breaks,
            bi: 0,
            channels,
            out_times,
            oi: 0,
            trace,
            stats: RunStats::default(),
            hits: vec![false; rates.len()],
            rates,
            next_hit,
            t: spec.t_start,
            x,
            seg: Segment {
                t0: spec.t_start,
                x0: vec![0.0; n],
                f0: vec![0.0; n],
                t1: spec.t_start,
                x1: vec![0.0; n],
                f1: vec![0.0; n],
            },
            f_valid: false,
            g0: vec![0.0; n_g],
            g1: vec![0.0; n_g],
            gm: vec![0.0; n_g],
            g1_is_now: false,
            xm: vec![0.0; n],
            stalled_events: 0,
            last_report: spec.t_start,
            guard: None,
        }
    }

    fn run(mut self, progress: &mut dyn FnMut(f64) -> bool) -> Result<Trace, Error> {
        self.sys.outputs_at(self.t, &self.x)?;
        if let Some(g) = &self.guard {
            g.check_start(self.sys.model, self.t, &self.x, self.t_end - self.t_start)?;
        }
        loop {
            let any_hit = self.sample_hits()?;
            self.events_at_start(any_hit)?;
            self.record_due_outputs()?;
            if self.at_end() {
                break;
            }
            self.report_progress(progress)?;
            let target = self.next_stop();
            self.step(target)?;
            let crossed = self.crossed()?;
            if crossed || self.interpolate {
                self.end_slopes()?;
            }
            let t_event = if crossed {
                self.locate_crossing()?
            } else {
                self.t
            };
            if self.interpolate {
                self.record_interpolated(t_event)?;
            }
            if crossed {
                self.apply_crossing(t_event)?;
            } else {
                self.carry_end_slope();
            }
            self.g1_is_now = !crossed;
            if self.every_step {
                self.step_accepted()?;
            }
        }
        progress(1.0);
        Ok(self.finish())
    }

    /// Fires the sample rates due now; true when any fired.
    fn sample_hits(&mut self) -> Result<bool, Error> {
        let t = self.t;
        let mut any_hit = false;
        for r in 0..self.rates.len() {
            let th = self.next_hit[r] as f64 * self.rates[r];
            self.hits[r] = th <= t + 1e-12 * t.abs().max(1.0);
            if self.hits[r] {
                self.next_hit[r] += 1;
                any_hit = true;
            }
        }
        if any_hit {
            self.sys.set_inputs(t);
            self.sys
                .model
                .sample_hit(t, &mut self.x, &self.hits)
                .map_err(Error::Sim)?;
            self.stepper.reset();
            self.f_valid = false;
        }
        Ok(any_hit)
    }

    /// The event functions at the step's start into `g0`: those of the last step's end
    /// unless a sample hit changed the state since.
    fn events_at_start(&mut self, any_hit: bool) -> Result<(), Error> {
        if self.g0.is_empty() {
            return Ok(());
        }
        if self.g1_is_now && !any_hit {
            std::mem::swap(&mut self.g0, &mut self.g1);
        } else {
            self.sys.outputs_at(self.t, &self.x)?;
            self.sys.model.zero_crossings(self.t, &self.x, &mut self.g0);
        }
        Ok(())
    }

    /// Records the outputs due at the current time, evaluated at their own time (an
    /// event located by bisection may end a hair before it: a step source at that time
    /// then reads its new value, as a fixed-step run and co-simulation read it).
    fn record_due_outputs(&mut self) -> Result<(), Error> {
        let t = self.t;
        while self.oi < self.out_times.len()
            && self.out_times[self.oi] <= t + 1e-12 * t.abs().max(1.0)
        {
            let at = self.out_times[self.oi];
            self.sys.outputs_at(at, &self.x)?;
            self.record(at);
        }
        Ok(())
    }

    /// Appends the signals the model holds now as the next output sample, at `time`.
    fn record(&mut self, time: f64) {
        self.trace.time.push(time);
        for (c, ch) in self.channels.iter().enumerate() {
            self.trace.values[c].push(self.sys.model.signal(ch.slot));
        }
        self.oi += 1;
    }

    fn at_end(&self) -> bool {
        self.t >= self.t_end - 1e-12 * self.t_end.abs().max(1.0)
    }

    /// Tells `progress` the fraction done every 1 % of the span; it may cancel, and so
    /// may a [`crate::stop::request`].
    fn report_progress(&mut self, progress: &mut dyn FnMut(f64) -> bool) -> Result<(), Error> {
        let span = self.t_end - self.t_start;
        if self.t - self.last_report > 0.01 * span {
            self.last_report = self.t;
            if !progress((self.t - self.t_start) / span) || crate::stop::requested() {
                return Err(SimError::Cancelled { t: self.t }.into());
            }
        }
        Ok(())
    }

    /// Where the next step must end: the end of the run, the next breakpoint, the next
    /// sample hit, and (for fixed-step solvers) the next output time.
    fn next_stop(&mut self) -> f64 {
        while self.bi < self.breaks.len() && self.breaks[self.bi] <= self.t + 1e-12 {
            self.bi += 1;
        }
        let mut target = self.t_end;
        if self.oi < self.out_times.len() && !self.interpolate {
            target = target.min(self.out_times[self.oi]);
        }
        if self.bi < self.breaks.len() {
            target = target.min(self.breaks[self.bi]);
        }
        for r in 0..self.rates.len() {
            target = target.min(self.next_hit[r] as f64 * self.rates[r]);
        }
        target
    }

    /// One accepted step of the solver towards `target`; the segment keeps its start.
    fn step(&mut self, target: f64) -> Result<(), Error> {
        self.seg.t0 = self.t;
        self.seg.x0.copy_from_slice(&self.x);
        self.t = if self.x.is_empty() {
            target
        } else {
            match self
                .stepper
                .step(&mut self.sys, self.t, &mut self.x, target)
            {
                Ok(t) => t,
                Err(e) => return Err(self.explain(e)),
            }
        };
        self.stats.steps += 1;
        if let Some(g) = &self.guard {
            let start = (self.seg.t0, &self.seg.x0[..]);
            g.check_step(self.sys.model, start, self.t, &self.x)?;
        }
        Ok(())
    }

    /// A solver's failure named by its state; an explicit run's told as divergence.
    fn explain(&mut self, e: SimError) -> Error {
        let e = match &self.guard {
            Some(g) => g.explain(self.sys.model, (self.seg.t0, &self.seg.x0), e),
            None => e,
        };
        name_state(e, self.sys.model)
    }

    /// The event functions at the step's end into `g1`; true when one changed sign.
    fn crossed(&mut self) -> Result<bool, Error> {
        if self.g0.is_empty() {
            return Ok(false);
        }
        self.sys.outputs_at(self.t, &self.x)?;
        self.sys.model.zero_crossings(self.t, &self.x, &mut self.g1);
        Ok(sign_changed(&self.g0, &self.g1))
    }

    /// Completes the segment with the step's end and the slopes at both ends (the one
    /// at the start only when it is not known already).
    fn end_slopes(&mut self) -> Result<(), Error> {
        if !self.f_valid {
            self.sys.rhs(self.seg.t0, &self.seg.x0, &mut self.seg.f0)?;
        }
        self.sys.rhs(self.t, &self.x, &mut self.seg.f1)?;
        self.seg.t1 = self.t;
        self.seg.x1.copy_from_slice(&self.x);
        Ok(())
    }

    /// Bisection on the interpolated states for the earliest sign change in the step:
    /// the event time. Stops the run when events keep firing at once (chattering).
    fn locate_crossing(&mut self) -> Result<f64, Error> {
        let (mut a, mut b) = (self.seg.t0, self.seg.t1);
        for _ in 0..60 {
            let m = 0.5 * (a + b);
            self.seg.at(m, &mut self.xm);
            self.sys.outputs_at(m, &self.xm)?;
            self.sys.model.zero_crossings(m, &self.xm, &mut self.gm);
            if sign_changed(&self.g0, &self.gm) {
                b = m;
            } else {
                a = m;
            }
            if b - a <= 1e-12 * b.abs().max(1e-3) {
                break;
            }
        }
        let t_event = b;
        if t_event - self.seg.t0 <= STALLED_EVENT_SPAN * t_event.abs().max(1e-3) {
            self.stalled_events += 1;
            if self.stalled_events > MAX_STALLED_EVENTS {
                return Err(chattering(self.sys.model, &self.g0, &self.g1, t_event).into());
            }
        } else {
            self.stalled_events = 0;
        }
        Ok(t_event)
    }

    /// Records the output times inside the step before `until` from the segment. A time
    /// at `until` itself is left to [`Driver::record_due_outputs`], after the sample hits
    /// and events there, as every solver and co-simulation records it.
    fn record_interpolated(&mut self, until: f64) -> Result<(), Error> {
        let before = until - 1e-12 * until.abs().max(1.0);
        while self.oi < self.out_times.len()
            && self.out_times[self.oi] < before
            && self.out_times[self.oi] > self.seg.t0
        {
            let to = self.out_times[self.oi];
            self.seg.at(to, &mut self.xm);
            self.sys.outputs_at(to, &self.xm)?;
            self.record(to);
        }
        Ok(())
    }

    /// Moves the run back to the event at `t_event` and lets each block whose event
    /// function changed sign handle it; the solver restarts from there.
    fn apply_crossing(&mut self, t_event: f64) -> Result<(), Error> {
        self.seg.at(t_event, &mut self.x);
        self.t = t_event;
        self.sys.outputs_at(self.t, &self.x)?;
        self.sys.model.zero_crossings(self.t, &self.x, &mut self.gm);
        for k in 0..self.g0.len() {
            if (self.g0[k] < 0.0) != (self.gm[k] < 0.0) {
                self.sys.model.handle_crossing(k, self.t, &mut self.x);
            }
        }
        self.stepper.reset();
        self.stats.events += 1;
        self.sys.outputs_at(self.t, &self.x)?;
        self.f_valid = false;
        Ok(())
    }

    /// Without an event the step's end is the next step's start, and so is its slope
    /// (known when the segment was completed).
    fn carry_end_slope(&mut self) {
        std::mem::swap(&mut self.seg.f0, &mut self.seg.f1);
        self.f_valid = self.interpolate;
    }

    /// Tells the blocks that run once per accepted step that a step was accepted.
    fn step_accepted(&mut self) -> Result<(), Error> {
        self.sys.outputs_at(self.t, &self.x)?;
        self.sys.model.step_accepted(self.t, &mut self.x);
        self.f_valid = false;
        self.g1_is_now = false;
        Ok(())
    }

    fn finish(mut self) -> Trace {
        self.stats.rhs_evals = self.sys.rhs_evals;
        self.trace.stats = self.stats;
        self.trace.final_state = self.x;
        self.trace
    }
}

/// Whether an event function differs in sign between `a` and `b`.
fn sign_changed(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).any(|(a, b)| (*a < 0.0) != (*b < 0.0))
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
