//! Co-simulation: a model advanced from one communication point to the next with its own
//! solver, its inputs held over each step (an FMU's `doStep`, a model embedded as a
//! discrete block). The phases of a step are those of [`crate::simulate()`]: sample hits,
//! one accepted solver step, zero crossings located by bisection on the interpolated
//! states, history updates. Solver history survives communication points, so a series of
//! steps costs what one run stopping at each point costs.

use crate::compiled::Compiled;
use crate::diagram::Simulation;
use crate::error::{Error, Result, SimError};
use crate::simulate::{chattering, hermite, name_state, MAX_STALLED_EVENTS, STALLED_EVENT_SPAN};
use crate::solver::{self, OdeSystem, Stepper, Tolerances};
use crate::trace::RunStats;

/// A model being co-simulated: its compiled form, solver, time and state.
pub struct CoSimulation {
    model: Compiled,
    stepper: Box<dyn Stepper>,
    t: f64,
    x: Vec<f64>,
    rates: Vec<f64>,
    /// Per rate: the index of its next sample hit (hits at the current time are done).
    next_hit: Vec<u64>,
    hits: Vec<bool>,
    stats: RunStats,
    scratch: Scratch,
}

/// Buffers of one step (kept: stepping allocates nothing).
struct Scratch {
    g0: Vec<f64>,
    g1: Vec<f64>,
    gm: Vec<f64>,
    x_prev: Vec<f64>,
    f0: Vec<f64>,
    f1: Vec<f64>,
    xm: Vec<f64>,
    x1: Vec<f64>,
}

/// The model as the solver sees it: inputs fixed for the step.
struct Plant<'a> {
    model: &'a mut Compiled,
    rhs_evals: &'a mut usize,
}

impl OdeSystem for Plant<'_> {
    fn dim(&self) -> usize {
        self.model.n_states()
    }
    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimError> {
        *self.rhs_evals += 1;
        self.model.derivatives(t, x, dx)
    }
}

impl CoSimulation {
    /// Starts `model` at `t_start` from its initial state with the solver settings of
    /// `sim`; the sample hits due at `t_start` run with the inputs set before the first
    /// [`CoSimulation::advance`] (call [`CoSimulation::start`] after setting them).
    pub fn new(model: Compiled, sim: &Simulation, t_start: f64) -> Result<CoSimulation> {
        let n = model.n_states();
        let stepper = stepper_for(&model, sim)?;
        if !t_start.is_finite() {
            return Err(Error::Usage(format!(
                "start time must be finite, got {t_start}"
            )));
        }
        let rates = model.sample_periods();
        let next_hit = rates
            .iter()
            .map(|p| (t_start / p - 1e-9).ceil().max(0.0) as u64)
            .collect();
        let n_g = model.n_crossings();
        Ok(CoSimulation {
            x: model.initial_state(),
            hits: vec![false; rates.len()],
            rates,
            next_hit,
            stepper,
            t: t_start,
            model,
            stats: RunStats::default(),
            scratch: Scratch {
                g0: vec![0.0; n_g],
                g1: vec![0.0; n_g],
                gm: vec![0.0; n_g],
                x_prev: vec![0.0; n],
                f0: vec![0.0; n],
                f1: vec![0.0; n],
                xm: vec![0.0; n],
                x1: vec![0.0; n],
            },
        })
    }

    pub fn time(&self) -> f64 {
        self.t
    }
    pub fn model(&self) -> &Compiled {
        &self.model
    }
    /// The continuous state now.
    pub fn state(&self) -> &[f64] {
        &self.x
    }
    pub fn stats(&self) -> RunStats {
        self.stats
    }
    /// Sets root inport `k`; it holds until set again.
    pub fn set_input(&mut self, k: usize, value: f64) {
        self.model.set_input(k, value);
    }
    /// Evaluates the signals at the current time and state; read them with
    /// [`Compiled::signal`] through [`CoSimulation::model`].
    pub fn evaluate(&mut self) -> Result<()> {
        self.model.eval_outputs(self.t, &self.x)?;
        Ok(())
    }
    /// The value of root outport `k` at the current time (evaluates if needed).
    pub fn output(&mut self, k: usize) -> Result<f64> {
        self.evaluate()?;
        Ok(self.model.signal(self.model.outputs()[k].slot))
    }

    /// Runs the sample hits due now (the discrete blocks' first update at the start
    /// time sees the inputs set by then).
    pub fn start(&mut self) -> Result<()> {
        self.sample_hits_due()?;
        self.evaluate()
    }

    /// Replaces the model by `model` compiled from the same diagram with other
    /// parameters, keeping the time, the continuous and the discrete states and the
    /// inputs. Refused for models whose blocks keep a history (delays), which a new
    /// compilation would lose.
    pub fn retune(&mut self, mut model: Compiled) -> Result<()> {
        if model.n_states() != self.model.n_states()
            || model.sample_periods() != self.rates
            || model.n_crossings() != self.model.n_crossings()
            || model.discrete_states().len() != self.model.discrete_states().len()
        {
            return Err(Error::Usage(
                "the new parameters change the model's structure (states, rates or events)".into(),
            ));
        }
        if self.model.has_every_step() {
            return Err(Error::Usage(
                "parameters of a model with history blocks (delays) can only be set before \
                 the simulation starts"
                    .into(),
            ));
        }
        model.set_discrete_states(self.model.discrete_states());
        for k in 0..self.model.inputs().len() {
            let v = self.model.signal(self.model.inputs()[k].slot);
            model.set_input(k, v);
        }
        self.model = model;
        self.stepper.reset();
        self.evaluate()
    }

    /// Advances to `t_end` with the inputs held. Sample hits at `t_end` run before it
    /// returns, as `simulate` runs them before recording the outputs at a time.
    pub fn advance(&mut self, t_end: f64) -> Result<()> {
        if t_end.is_nan() || t_end < self.t {
            return Err(Error::Usage(format!(
                "cannot step from t = {} s back to t = {t_end} s",
                self.t
            )));
        }
        let n_g = self.model.n_crossings();
        let every_step = self.model.has_every_step();
        let mut stalled_events = 0usize;
        let close = |a: f64, b: f64| a >= b - 1e-12 * b.abs().max(1.0);
        while !close(self.t, t_end) {
            // Event functions at the step's start.
            if n_g > 0 {
                self.evaluate()?;
                self.model
                    .zero_crossings(self.t, &self.x, &mut self.scratch.g0);
            }
            let mut target = t_end;
            for (r, p) in self.rates.iter().enumerate() {
                target = target.min(self.next_hit[r] as f64 * p);
            }

            // One accepted step.
            let s = &mut self.scratch;
            let t_prev = self.t;
            s.x_prev.copy_from_slice(&self.x);
            let mut evals = 0;
            let mut plant = Plant {
                model: &mut self.model,
                rhs_evals: &mut evals,
            };
            let mut t = if self.x.is_empty() {
                target
            } else {
                self.stepper
                    .step(&mut plant, t_prev, &mut self.x, target)
                    .map_err(|e| name_state(e, plant.model))?
            };
            self.stats.steps += 1;
            let mut crossed = false;
            if n_g > 0 {
                plant.model.eval_outputs(t, &self.x)?;
                plant.model.zero_crossings(t, &self.x, &mut s.g1);
                crossed = (0..n_g).any(|k| (s.g0[k] < 0.0) != (s.g1[k] < 0.0));
            }
            if crossed {
                // Bisection on the interpolated states for the earliest sign change.
                plant.rhs(t_prev, &s.x_prev, &mut s.f0)?;
                plant.rhs(t, &self.x, &mut s.f1)?;
                s.x1.copy_from_slice(&self.x);
                let (mut a, mut b) = (t_prev, t);
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    hermite(t_prev, &s.x_prev, &s.f0, t, &s.x1, &s.f1, m, &mut s.xm);
                    plant.model.eval_outputs(m, &s.xm)?;
                    plant.model.zero_crossings(m, &s.xm, &mut s.gm);
                    if (0..n_g).any(|k| (s.g0[k] < 0.0) != (s.gm[k] < 0.0)) {
                        b = m;
                    } else {
                        a = m;
                    }
                    if b - a <= 1e-12 * b.abs().max(1e-3) {
                        break;
                    }
                }
                let t_event = b;
                if t_event - t_prev <= STALLED_EVENT_SPAN * t_event.abs().max(1e-3) {
                    stalled_events += 1;
                    if stalled_events > MAX_STALLED_EVENTS {
                        return Err(chattering(plant.model, &s.g0, &s.g1, t_event).into());
                    }
                } else {
                    stalled_events = 0;
                }
                hermite(
                    t_prev,
                    &s.x_prev,
                    &s.f0,
                    t,
                    &s.x1,
                    &s.f1,
                    t_event,
                    &mut self.x,
                );
                t = t_event;
                plant.model.eval_outputs(t, &self.x)?;
                plant.model.zero_crossings(t, &self.x, &mut s.gm);
                for k in 0..n_g {
                    if (s.g0[k] < 0.0) != (s.gm[k] < 0.0) {
                        plant.model.handle_crossing(k, t, &mut self.x);
                    }
                }
                self.stepper.reset();
                self.stats.events += 1;
            }
            self.stats.rhs_evals += evals;
            self.t = t;
            if every_step {
                self.evaluate()?;
                self.model.step_accepted(self.t, &mut self.x);
            }
            self.sample_hits_due()?;
        }
        self.t = t_end;
        self.evaluate()
    }

    /// Updates the discrete blocks whose sample hit is due at the current time.
    fn sample_hits_due(&mut self) -> Result<()> {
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
            self.model.sample_hit(t, &mut self.x, &self.hits)?;
            self.stepper.reset();
        }
        Ok(())
    }
}

/// The solver `sim` names, with its tolerances scaled by the model's states.
fn stepper_for(model: &Compiled, sim: &Simulation) -> Result<Box<dyn Stepper>> {
    let fixed = !matches!(sim.solver.as_str(), "stiff" | "rodas4" | "dopri5");
    let h_max = match (fixed, sim.dt) {
        (_, Some(dt)) if dt > 0.0 => dt,
        (true, _) => {
            return Err(Error::Usage(format!(
                "solver '{}' needs a step: set simulation.dt or --dt",
                sim.solver
            )))
        }
        (false, _) => f64::INFINITY,
    };
    for (name, v) in [("rtol", sim.rtol), ("atol", sim.atol)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(Error::Usage(format!(
                "simulation.{name} must be a positive number, got {v}"
            )));
        }
    }
    let tol = Tolerances {
        rtol: sim.rtol,
        atol: model.state_scales().iter().map(|s| s * sim.atol).collect(),
        h_max,
        h_min: 1e-13,
    };
    let mut stepper =
        solver::by_name(&sim.solver, model.n_states().max(1), &tol).ok_or_else(|| {
            Error::Usage(format!(
                "unknown solver '{}' (solvers: {})",
                sim.solver,
                solver::SOLVER_NAMES.join(", ")
            ))
        })?;
    stepper.set_structure(&model.jacobian_structure());
    Ok(stepper)
}
