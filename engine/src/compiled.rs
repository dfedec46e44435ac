//! The flat, validated model the solvers drive: an ordered evaluation list, algebraic
//! loops with their unknowns, and contiguous state and signal buffers. Evaluating it
//! allocates nothing.

use crate::block::{Block, Io, SampleTime};
use crate::error::SimError;
use crate::kernel::{Blocks, Kernel};
use crate::solver::dense::{lu_factor, lu_solve};
use crate::units::Quantity;

/// Where one block's data lives in the shared buffers.
#[derive(Clone, Debug, Default)]
pub(crate) struct Slot {
    pub inputs: std::ops::Range<usize>,
    pub outputs: std::ops::Range<usize>,
    pub states: std::ops::Range<usize>,
    pub discrete: std::ops::Range<usize>,
    pub crossings: std::ops::Range<usize>,
}

/// One step of the evaluation list.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Step {
    Block(usize),
    Loop(usize),
}

/// An algebraic loop: unknowns are the outputs of the torn blocks, solved each
/// evaluation by damped Newton on scaled unknowns.
pub(crate) struct AlgebraicLoop {
    /// Blocks evaluated from the guesses, in order.
    pub order: Vec<usize>,
    /// Blocks whose outputs are the unknowns (constraint blocks included).
    pub torn: Vec<usize>,
    /// Per torn block: a constraint block (residual = its inputs) or a torn ordinary
    /// block (residual = its recomputed outputs minus the guess).
    pub constraint: Vec<bool>,
    /// Signal slots of the unknowns and their typical sizes.
    pub unknowns: Vec<usize>,
    pub scale: Vec<f64>,
    /// Residual scales (constraint inputs are scaled by their own quantity).
    pub residual_scale: Vec<f64>,
    pub names: String,
    z: Vec<f64>,
    r: Vec<f64>,
    r_trial: Vec<f64>,
    dz: Vec<f64>,
    jac: Vec<f64>,
    piv: Vec<usize>,
}

impl AlgebraicLoop {
    pub fn new(
        order: Vec<usize>,
        torn: Vec<usize>,
        constraint: Vec<bool>,
        unknowns: Vec<usize>,
        scale: Vec<f64>,
        residual_scale: Vec<f64>,
        names: String,
    ) -> Self {
        let n = unknowns.len();
        AlgebraicLoop {
            order,
            torn,
            constraint,
            unknowns,
            scale,
            residual_scale,
            names,
            z: vec![0.0; n],
            r: vec![0.0; n],
            r_trial: vec![0.0; n],
            dz: vec![0.0; n],
            jac: vec![0.0; n * n],
            piv: vec![0; n],
        }
    }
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
}

/// The compiled model. It runs once: compile again for another run (compiling is cheap).
pub struct Compiled {
    pub(crate) blocks: Vec<Box<dyn Block>>,
    pub(crate) info: Vec<BlockInfo>,
    pub(crate) slots: Vec<Slot>,
    pub(crate) input_map: Vec<usize>,
    /// Per input slot: does the block's output depend on it at once (feedthrough)?
    pub(crate) input_direct: Vec<bool>,
    pub(crate) schedule: Vec<Step>,
    pub(crate) loops: Vec<AlgebraicLoop>,
    pub(crate) signals: Vec<f64>,
    pub(crate) signal_names: Vec<String>,
    pub(crate) signal_quantity: Vec<Quantity>,
    pub(crate) scratch_u: Vec<f64>,
    pub(crate) scratch_y: Vec<f64>,
    pub(crate) x0: Vec<f64>,
    pub(crate) d: Vec<f64>,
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

/// Copies a block's inputs from the signal buffer into `scratch`; returns them.
#[inline(always)]
fn gather<'a>(s: &Slot, input_map: &[usize], signals: &[f64], scratch: &'a mut [f64]) -> &'a [f64] {
    let u = &mut scratch[..s.inputs.len()];
    for (dst, &src) in u.iter_mut().zip(&input_map[s.inputs.clone()]) {
        *dst = signals[src];
    }
    u
}

/// Evaluates one block's outputs into the signal buffer.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn eval_block(
    b: usize,
    t: f64,
    x: &[f64],
    d: &[f64],
    blocks: &[Box<dyn Block>],
    slots: &[Slot],
    input_map: &[usize],
    signals: &mut [f64],
    scratch_u: &mut [f64],
) {
    let s = &slots[b];
    let io = Io {
        t,
        u: gather(s, input_map, signals, scratch_u),
        x: &x[s.states.clone()],
        d: &d[s.discrete.clone()],
    };
    blocks[b].outputs(&io, &mut signals[s.outputs.clone()]);
}

fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, &a| {
        if a.is_nan() {
            f64::INFINITY
        } else {
            m.max(a.abs())
        }
    })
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
        self.signals[slot]
    }
    /// Sets root inport `k` for the next evaluations.
    #[inline]
    pub fn set_input(&mut self, k: usize, value: f64) {
        let slot = self.inputs[k].slot;
        if self.signals[slot].to_bits() != value.to_bits() {
            self.signals[slot] = value;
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
            let blocks = Blocks::new(&self.blocks, &self.types);
            k.eval(
                &blocks,
                t,
                x,
                &self.d,
                &mut self.signals,
                &mut self.evaluated.dx,
            );
            self.evaluated.has_dx = true;
        } else {
            self.eval_schedule(t, x)?;
        }
        self.evaluated.valid = true;
        Ok(())
    }

    /// Evaluates block `b`'s outputs at (t, x) into the signal buffer.
    #[inline(always)]
    fn eval_one(&mut self, b: usize, t: f64, x: &[f64]) {
        eval_block(
            b,
            t,
            x,
            &self.d,
            &self.blocks,
            &self.slots,
            &self.input_map,
            &mut self.signals,
            &mut self.scratch_u,
        );
    }

    /// Writes the outputs of the constant blocks (once, when compiled).
    pub(crate) fn eval_constants(&mut self) {
        let x0 = std::mem::take(&mut self.x0);
        for i in 0..self.constants.len() {
            self.eval_one(self.constants[i], 0.0, &x0);
        }
        self.x0 = x0;
    }

    fn eval_schedule(&mut self, t: f64, x: &[f64]) -> Result<(), SimError> {
        for i in 0..self.schedule.len() {
            match self.schedule[i] {
                Step::Block(b) => self.eval_one(b, t, x),
                Step::Loop(l) => self.solve_loop(l, t, x)?,
            }
        }
        Ok(())
    }

    /// dx = f(t, x): outputs, then every block's derivatives.
    pub fn derivatives(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimError> {
        if let Some(k) = &self.kernel {
            let blocks = Blocks::new(&self.blocks, &self.types);
            let e = &mut self.evaluated;
            if e.hit_or_record(t, x) && e.has_dx {
                copy(dx, &e.dx);
            } else {
                // (a point evaluated again only recomputes the same outputs)
                k.eval(&blocks, t, x, &self.d, &mut self.signals, dx);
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
            let s = &self.slots[b];
            let io = Io {
                t,
                u: gather(s, &self.input_map, &self.signals, &mut self.scratch_u),
                x: &x[s.states.clone()],
                d: &self.d[s.discrete.clone()],
            };
            self.blocks[b].derivatives(&io, &mut dx[s.states.clone()]);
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
                let s = &self.slots[b];
                for (k, &v) in self.signals[s.outputs.clone()].iter().enumerate() {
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
        for (b, s) in self.slots.iter().enumerate() {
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

    /// Evaluates the loop's residual for the scaled guess in `lp.z`, into `out`.
    #[allow(clippy::too_many_arguments)]
    fn loop_residual(
        lp: &AlgebraicLoop,
        z: &[f64],
        out: &mut [f64],
        t: f64,
        x: &[f64],
        d: &[f64],
        blocks: &[Box<dyn Block>],
        slots: &[Slot],
        input_map: &[usize],
        signals: &mut [f64],
        scratch_u: &mut [f64],
        scratch_y: &mut [f64],
    ) {
        for (k, &slot) in lp.unknowns.iter().enumerate() {
            signals[slot] = z[k] * lp.scale[k];
        }
        for &b in &lp.order {
            eval_block(b, t, x, d, blocks, slots, input_map, signals, scratch_u);
        }
        let mut k = 0;
        for (ti, &b) in lp.torn.iter().enumerate() {
            let s = &slots[b];
            let n_out = s.outputs.len();
            let io = Io {
                t,
                u: gather(s, input_map, signals, scratch_u),
                x: &x[s.states.clone()],
                d: &d[s.discrete.clone()],
            };
            if lp.constraint[ti] {
                blocks[b].residuals(&io, &mut scratch_y[..n_out]);
                for j in 0..n_out {
                    out[k + j] = scratch_y[j] / lp.residual_scale[k + j];
                }
            } else {
                blocks[b].outputs(&io, &mut scratch_y[..n_out]);
                for j in 0..n_out {
                    out[k + j] =
                        (scratch_y[j] - signals[s.outputs.start + j]) / lp.residual_scale[k + j];
                }
            }
            k += n_out;
        }
    }

    fn solve_loop(&mut self, l: usize, t: f64, x: &[f64]) -> Result<(), SimError> {
        const TOL: f64 = 1e-10;
        let lp = &mut self.loops[l];
        let n = lp.unknowns.len();
        for k in 0..n {
            lp.z[k] = self.signals[lp.unknowns[k]] / lp.scale[k];
        }
        let mut z = std::mem::take(&mut lp.z);
        let mut r = std::mem::take(&mut lp.r);
        let mut rt = std::mem::take(&mut lp.r_trial);
        let mut dz = std::mem::take(&mut lp.dz);
        let mut jac = std::mem::take(&mut lp.jac);
        let mut piv = std::mem::take(&mut lp.piv);
        let lp = &self.loops[l];
        macro_rules! residual {
            ($z:expr, $out:expr) => {
                Self::loop_residual(
                    lp,
                    $z,
                    $out,
                    t,
                    x,
                    &self.d,
                    &self.blocks,
                    &self.slots,
                    &self.input_map,
                    &mut self.signals,
                    &mut self.scratch_u,
                    &mut self.scratch_y,
                )
            };
        }
        residual!(&z, &mut r);
        let mut norm = norm_inf(&r);
        let mut ok = norm < TOL;
        for _ in 0..60 {
            if ok {
                break;
            }
            for j in 0..n {
                let h = 1e-7 * z[j].abs().max(1e-3);
                let zj = z[j];
                z[j] = zj + h;
                residual!(&z, &mut rt);
                z[j] = zj;
                for i in 0..n {
                    jac[i * n + j] = (rt[i] - r[i]) / h;
                }
            }
            if lu_factor(&mut jac, n, &mut piv).is_err() {
                break;
            }
            for i in 0..n {
                dz[i] = -r[i];
            }
            lu_solve(&jac, n, &piv, &mut dz);
            let mut lambda = 1.0;
            loop {
                for i in 0..n {
                    rt[i] = z[i] + lambda * dz[i];
                }
                std::mem::swap(&mut rt, &mut z);
                residual!(&z, &mut rt);
                let trial = norm_inf(&rt);
                if trial < (1.0 - 1e-4 * lambda) * norm || lambda < 1e-3 {
                    std::mem::swap(&mut rt, &mut r);
                    norm = trial;
                    break;
                }
                // undo: z holds the trial point, rt its residual; recover z from the step
                for i in 0..n {
                    z[i] -= lambda * dz[i];
                }
                lambda *= 0.5;
            }
            ok = norm < TOL;
        }
        // leave the signals consistent with the final unknowns
        residual!(&z, &mut rt);
        let names = lp.names.clone();
        let lp = &mut self.loops[l];
        lp.z = z;
        lp.r = r;
        lp.r_trial = rt;
        lp.dz = dz;
        lp.jac = jac;
        lp.piv = piv;
        if !ok {
            return Err(SimError::LoopFailed {
                t,
                blocks: names,
                residual: norm,
            });
        }
        Ok(())
    }

    /// Evaluates the event functions at (t, x) into `g` (outputs must be current).
    pub fn zero_crossings(&mut self, t: f64, x: &[f64], g: &mut [f64]) {
        for &b in &self.with_crossings {
            let s = &self.slots[b];
            let io = Io {
                t,
                u: gather(s, &self.input_map, &self.signals, &mut self.scratch_u),
                x: &x[s.states.clone()],
                d: &self.d[s.discrete.clone()],
            };
            self.blocks[b].zero_crossings(&io, &mut g[s.crossings.clone()]);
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
        let s = &self.slots[b];
        let u = gather(s, &self.input_map, &self.signals, &mut self.scratch_u);
        f(
            self.blocks[b].as_mut(),
            t,
            u,
            &mut x[s.states.clone()],
            &mut self.d[s.discrete.clone()],
        );
    }

    /// Local index of global crossing `k` within its block.
    pub(crate) fn crossing_owner(&self, k: usize) -> Option<(usize, usize)> {
        self.slots
            .iter()
            .position(|s| s.crossings.contains(&k))
            .map(|b| (b, k - self.slots[b].crossings.start))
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
                self.eval_one(b, t, x);
            }
        }
        self.eval_outputs(t, x)
    }

    /// After an accepted step: updates the `EveryStep` blocks (outputs must be current).
    pub fn step_accepted(&mut self, t: f64, x: &mut [f64]) {
        for i in 0..self.every_step.len() {
            let b = self.every_step[i];
            self.call_update(b, t, x, |blk, t, u, x, d| blk.update(t, u, x, d));
        }
    }

    pub fn has_every_step(&self) -> bool {
        !self.every_step.is_empty()
    }
}
