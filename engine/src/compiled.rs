//! The flat, validated model the solvers drive: an ordered evaluation list over the
//! blocks and their contiguous buffers (`evaluator.rs`), the algebraic loops
//! (`algebraic_loop.rs`), the cache of the last evaluated point and, if attached,
//! a generated kernel. Evaluating it allocates nothing.

pub(crate) use crate::algebraic_loop::AlgebraicLoop;
use crate::block::{Block, SampleTime};
use crate::error::SimError;
use crate::evaluator::Evaluator;
pub(crate) use crate::evaluator::Slot;
use crate::kernel::{Blocks, Kernel};
use crate::units::Quantity;

/// One step of the evaluation list.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Step {
    Block(usize),
    Loop(usize),
}

/// A root inport: its name, quantity, signal slot and the value used without data.
#[derive(Clone, Debug)]
pub struct RootInput {
    pub name: String,
    pub quantity: Quantity,
    pub slot: usize,
    pub default: f64,
}

/// A root outport (or a probed signal).
#[derive(Clone, Debug)]
pub struct OutSignal {
    pub name: String,
    pub quantity: Quantity,
    pub slot: usize,
}

/// Static facts about a block instance (for messages, `check` and the editor).
#[derive(Clone, Debug)]
pub struct BlockInfo {
    pub path: String,
    pub kind: String,
    pub input_names: Vec<String>,
    pub output_names: Vec<String>,
    pub state_names: Vec<String>,
    pub sample_time: SampleTime,
    pub warnings: Vec<String>,
}

/// The compiled model. It runs once: compile again for another run (compiling is cheap).
pub struct Compiled {
    /// The blocks and the buffers they evaluate in.
    pub(crate) ev: Evaluator,
    pub(crate) info: Vec<BlockInfo>,
    /// Per input slot: does the block's output depend on it at once (feedthrough)?
    pub(crate) input_direct: Vec<bool>,
    pub(crate) schedule: Vec<Step>,
    pub(crate) loops: Vec<AlgebraicLoop>,
    pub(crate) signal_names: Vec<String>,
    pub(crate) signal_quantity: Vec<Quantity>,
    pub(crate) x0: Vec<f64>,
    pub(crate) state_scale: Vec<f64>,
    pub(crate) state_names: Vec<String>,
    pub(crate) inputs: Vec<RootInput>,
    pub(crate) outputs: Vec<OutSignal>,
    pub(crate) n_crossings: usize,
    /// Sample periods and the blocks at each, in evaluation order.
    pub(crate) rates: Vec<(f64, Vec<usize>)>,
    pub(crate) every_step: Vec<usize>,
    /// Blocks with continuous states, and blocks with event functions.
    pub(crate) with_states: Vec<usize>,
    pub(crate) with_crossings: Vec<usize>,
    /// Blocks with constant outputs, evaluated once (not in `schedule`).
    pub(crate) constants: Vec<usize>,
    /// The (t, x) the signals were last evaluated at, while nothing else changed since
    /// (inputs, discrete states): solvers and the driver ask for the same point often
    /// (event functions, recorded outputs, a step's first stage).
    pub(crate) evaluated: Evaluated,
    /// The concrete type of each block, and the generated kernel evaluating them (if one
    /// is attached: see [`crate::kernel`]).
    pub(crate) types: Vec<std::any::TypeId>,
    pub(crate) kernel: Option<Box<dyn Kernel>>,
}

/// The point of the last complete output evaluation and, when a kernel computed them
/// with the outputs for `eval_outputs`, the derivatives there. Its buffers are kept:
/// evaluating allocates nothing.
pub(crate) struct Evaluated {
    pub(crate) valid: bool,
    t: f64,
    x: Vec<f64>,
    dx: Vec<f64>,
    has_dx: bool,
}

impl Evaluated {
    pub(crate) fn new(n: usize) -> Self {
        Evaluated {
            valid: false,
            t: 0.0,
            x: vec![0.0; n],
            dx: vec![0.0; n],
            has_dx: false,
        }
    }
    /// Is (t, x) the evaluated point, bit for bit (a block may tell -0.0 from 0.0)? If
    /// not, it becomes the point being evaluated, still invalid: the caller validates it
    /// once the evaluation succeeded. One pass compares and copies.
    #[inline(always)]
    fn hit_or_record(&mut self, t: f64, x: &[f64]) -> bool {
        if x.len() != self.x.len() {
            self.x.resize(x.len(), 0.0);
            self.dx.resize(x.len(), 0.0);
            self.valid = false;
        }
        let mut differ = self.t.to_bits() ^ t.to_bits();
        for (a, b) in self.x.iter_mut().zip(x) {
            differ |= a.to_bits() ^ b.to_bits();
            *a = *b;
        }
        if self.valid && differ == 0 {
            return true;
        }
        self.t = t;
        self.valid = false;
        self.has_dx = false;
        false
    }
}

/// `dst = src` for a few values (a loop: no call to `memcpy`).
#[inline(always)]
fn copy(dst: &mut [f64], src: &[f64]) {
    for (a, b) in dst.iter_mut().zip(src) {
        *a = *b;
    }
}

impl Compiled {
    pub fn n_states(&self) -> usize {
        self.x0.len()
    }
    /// Initial continuous state.
    pub fn initial_state(&self) -> Vec<f64> {
        self.x0.clone()
    }
    pub fn state_names(&self) -> &[String] {
        &self.state_names
    }
    /// Typical size of each state (tolerance scaling).
    pub fn state_scales(&self) -> &[f64] {
        &self.state_scale
    }
    pub fn inputs(&self) -> &[RootInput] {
        &self.inputs
    }
    pub fn outputs(&self) -> &[OutSignal] {
        &self.outputs
    }
    pub fn blocks(&self) -> &[BlockInfo] {
        &self.info
    }
    /// Each block's warnings, as "block 'path' (kind): warning".
    pub fn warnings(&self) -> Vec<String> {
        self.info
            .iter()
            .flat_map(|b| {
                b.warnings
                    .iter()
                    .map(move |w| format!("block '{}' ({}): {w}", b.path, b.kind))
            })
            .collect()
    }
    /// The blocks of each algebraic loop, as paths.
    pub fn loop_descriptions(&self) -> Vec<String> {
        self.loops.iter().map(|l| l.names.clone()).collect()
    }
    /// Sample periods of the discrete blocks (s).
    pub fn sample_periods(&self) -> Vec<f64> {
        self.rates.iter().map(|r| r.0).collect()
    }
    pub fn n_crossings(&self) -> usize {
        self.n_crossings
    }
    /// The signal named `block.port` (subsystem blocks as `sub/block`), or an inport.
    pub fn probe(&self, path: &str) -> Option<OutSignal> {
        let slot = self.signal_names.iter().position(|n| n == path)?;
        Some(OutSignal {
            name: path.to_string(),
            quantity: self.signal_quantity[slot],
            slot,
        })
    }
    /// Names of all signals (for probes and the editor's scopes).
    pub fn signal_names(&self) -> &[String] {
        &self.signal_names
    }
    /// Current value of a signal slot (after an evaluation).
    pub fn signal(&self, slot: usize) -> f64 {
        self.ev.signals[slot]
    }
    /// Sets root inport `k` for the next evaluations.
    #[inline]
    pub fn set_input(&mut self, k: usize, value: f64) {
        let slot = self.inputs[k].slot;
        if self.ev.signals[slot].to_bits() != value.to_bits() {
            self.ev.signals[slot] = value;
            self.evaluated.valid = false;
        }
    }

    /// Evaluates every output at (t, x), solving the algebraic loops. Nothing is done
    /// when the signals already hold that point.
    pub fn eval_outputs(&mut self, t: f64, x: &[f64]) -> Result<(), SimError> {
        if self.evaluated.hit_or_record(t, x) {
            return Ok(());
        }
        if let Some(k) = &self.kernel {
            // The derivatives come almost free with the outputs: a step's first stage
            // usually asks for them at this point next.
            let ev = &mut self.ev;
            let blocks = Blocks::new(&ev.blocks, &self.types);
            k.eval(
                &blocks,
                t,
                x,
                &ev.d,
                &mut ev.signals,
                &mut self.evaluated.dx,
            );
            self.evaluated.has_dx = true;
        } else {
            self.eval_schedule(t, x)?;
        }
        self.evaluated.valid = true;
        Ok(())
    }

    /// Writes the outputs of the constant blocks (once, when compiled).
    pub(crate) fn eval_constants(&mut self) {
        for &b in &self.constants {
            self.ev.outputs(b, 0.0, &self.x0);
        }
    }

    fn eval_schedule(&mut self, t: f64, x: &[f64]) -> Result<(), SimError> {
        for i in 0..self.schedule.len() {
            match self.schedule[i] {
                Step::Block(b) => self.ev.outputs(b, t, x),
                Step::Loop(l) => self.loops[l].solve(t, x, &mut self.ev)?,
            }
        }
        Ok(())
    }

    /// dx = f(t, x): outputs, then every block's derivatives.
    pub fn derivatives(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimError> {
        if let Some(k) = &self.kernel {
            let ev = &mut self.ev;
            let blocks = Blocks::new(&ev.blocks, &self.types);
            let e = &mut self.evaluated;
            if e.hit_or_record(t, x) && e.has_dx {
                copy(dx, &e.dx);
            } else {
                // (a point evaluated again only recomputes the same outputs)
                k.eval(&blocks, t, x, &ev.d, &mut ev.signals, dx);
                e.valid = true;
            }
        } else {
            self.eval_outputs(t, x)?;
            self.interpreted_derivatives(t, x, dx);
        }
        if dx.iter().any(|v| !v.is_finite()) {
            return Err(self.blame_non_finite(t, dx));
        }
        Ok(())
    }

    fn interpreted_derivatives(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
        for &b in &self.with_states {
            self.ev.view(b, t, x, |block, io, s| {
                block.derivatives(io, &mut dx[s.states.clone()])
            });
        }
    }

    /// Finds the first block whose output or derivative is not finite.
    fn blame_non_finite(&self, t: f64, dx: &[f64]) -> SimError {
        let constants = self.constants.iter().map(|&b| Step::Block(b));
        for step in constants.chain(self.schedule.iter().copied()) {
            let members: Vec<usize> = match step {
                Step::Block(b) => vec![b],
                Step::Loop(l) => self.loops[l]
                    .order
                    .iter()
                    .chain(&self.loops[l].torn)
                    .copied()
                    .collect(),
            };
            for b in members {
                let s = &self.ev.slots[b];
                for (k, &v) in self.ev.signals[s.outputs.clone()].iter().enumerate() {
                    if !v.is_finite() {
                        return SimError::NonFinite {
                            t,
                            block: self.info[b].path.clone(),
                            what: format!("output '{}'", self.info[b].output_names[k]),
                            value: v,
                        };
                    }
                }
            }
        }
        for (b, s) in self.ev.slots.iter().enumerate() {
            for (k, &v) in dx[s.states.clone()].iter().enumerate() {
                if !v.is_finite() {
                    return SimError::NonFinite {
                        t,
                        block: self.info[b].path.clone(),
                        what: format!("derivative of state '{}'", self.info[b].state_names[k]),
                        value: v,
                    };
                }
            }
        }
        SimError::Other {
            t,
            message: "a derivative is not finite".into(),
        }
    }

    /// Evaluates the event functions at (t, x) into `g` (outputs must be current).
    pub fn zero_crossings(&mut self, t: f64, x: &[f64], g: &mut [f64]) {
        if let Some(k) = &self.kernel {
            let ev = &self.ev;
            k.crossings(
                &Blocks::new(&ev.blocks, &self.types),
                t,
                x,
                &ev.d,
                &ev.signals,
                g,
            );
            return;
        }
        for &b in &self.with_crossings {
            self.ev.view(b, t, x, |block, io, s| {
                block.zero_crossings(io, &mut g[s.crossings.clone()])
            });
        }
    }

    fn call_update(
        &mut self,
        b: usize,
        t: f64,
        x: &mut [f64],
        f: impl FnOnce(&mut dyn Block, f64, &[f64], &mut [f64], &mut [f64]),
    ) {
        self.evaluated.valid = false;
        self.ev.update(b, t, x, f);
    }

    /// Local index of global crossing `k` within its block.
    pub(crate) fn crossing_owner(&self, k: usize) -> Option<(usize, usize)> {
        let slots = &self.ev.slots;
        slots
            .iter()
            .position(|s| s.crossings.contains(&k))
            .map(|b| (b, k - slots[b].crossings.start))
    }

    /// Runs the event handler of crossing `k` (global index) at (t, x).
    pub fn handle_crossing(&mut self, k: usize, t: f64, x: &mut [f64]) {
        if let Some((b, local)) = self.crossing_owner(k) {
            self.call_update(b, t, x, |blk, t, u, x, d| {
                blk.on_zero_crossing(local, t, u, x, d)
            });
        }
    }

    /// Sample hit at t for the rates whose flags are set: updates those blocks in
    /// evaluation order, each seeing the fresh outputs of the blocks before it.
    pub fn sample_hit(&mut self, t: f64, x: &mut [f64], hits: &[bool]) -> Result<(), SimError> {
        self.eval_outputs(t, x)?;
        for (r, _) in hits.iter().enumerate().filter(|(_, hit)| **hit) {
            for i in 0..self.rates[r].1.len() {
                let b = self.rates[r].1[i];
                self.call_update(b, t, x, |blk, t, u, x, d| blk.update(t, u, x, d));
                self.ev.outputs(b, t, x);
            }
        }
        self.eval_outputs(t, x)
    }

    /// After an accepted step: updates the `EveryStep` blocks (outputs must be current).
    /// The evaluation at (t, x) stays valid when no updated block's outputs changed and
    /// none has continuous states or event functions (a transport delay longer than the
    /// step): the next step then starts without evaluating again.
    pub fn step_accepted(&mut self, t: f64, x: &mut [f64]) {
        let mut still_valid = self.evaluated.valid;
        for i in 0..self.every_step.len() {
            let b = self.every_step[i];
            self.call_update(b, t, x, |blk, t, u, x, d| blk.update(t, u, x, d));
            let s = &self.ev.slots[b];
            still_valid = still_valid && s.states.is_empty() && s.crossings.is_empty() && {
                let (now, before) = self.ev.trial(b, t, x, false);
                now.iter()
                    .zip(before)
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            };
        }
        self.evaluated.valid = still_valid;
    }

    pub fn has_every_step(&self) -> bool {
        !self.every_step.is_empty()
    }

    /// The discrete states of every block (held values, sampled integrators).
    pub fn discrete_states(&self) -> &[f64] {
        &self.ev.d
    }
    /// Sets the discrete states (as read by [`Compiled::discrete_states`] from a
    /// compilation of the same diagram).
    pub fn set_discrete_states(&mut self, d: &[f64]) {
        self.ev.d.copy_from_slice(d);
        self.evaluated.valid = false;
    }
}
