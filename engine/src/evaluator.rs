//! The blocks and the buffers an evaluation reads and writes: where each block's data
//! lives, the signals, the discrete states, and scratch space for one block's inputs and
//! trial outputs. Evaluating allocates nothing.

use crate::block::{Block, Io};

/// Where one block's data lives in the shared buffers.
#[derive(Clone, Debug, Default)]
pub(crate) struct Slot {
    pub inputs: std::ops::Range<usize>,
    pub outputs: std::ops::Range<usize>,
    pub states: std::ops::Range<usize>,
    pub discrete: std::ops::Range<usize>,
    pub crossings: std::ops::Range<usize>,
}

pub(crate) struct Evaluator {
    pub blocks: Vec<Box<dyn Block>>,
    pub slots: Vec<Slot>,
    /// Per input slot: the signal it reads.
    pub input_map: Vec<usize>,
    pub signals: Vec<f64>,
    /// Discrete states.
    pub d: Vec<f64>,
    scratch_u: Vec<f64>,
    scratch_y: Vec<f64>,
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

impl Evaluator {
    pub fn new(
        blocks: Vec<Box<dyn Block>>,
        slots: Vec<Slot>,
        input_map: Vec<usize>,
        signals: Vec<f64>,
        d: Vec<f64>,
    ) -> Self {
        let widest = |r: fn(&Slot) -> usize| slots.iter().map(r).max().unwrap_or(0);
        let (n_u, n_y) = (widest(|s| s.inputs.len()), widest(|s| s.outputs.len()));
        Evaluator {
            blocks,
            slots,
            input_map,
            signals,
            d,
            scratch_u: vec![0.0; n_u],
            scratch_y: vec![0.0; n_y],
        }
    }

    /// Block `b`'s outputs at (t, x), into the signal buffer.
    #[inline(always)]
    pub fn outputs(&mut self, b: usize, t: f64, x: &[f64]) {
        let s = &self.slots[b];
        let io = Io {
            t,
            u: gather(s, &self.input_map, &self.signals, &mut self.scratch_u),
            x: &x[s.states.clone()],
            d: &self.d[s.discrete.clone()],
        };
        self.blocks[b].outputs(&io, &mut self.signals[s.outputs.clone()]);
    }

    /// Calls `f` with block `b`, its view at (t, x) and its slot (the signals must be
    /// current): derivatives, event functions.
    #[inline(always)]
    pub fn view<R>(
        &mut self,
        b: usize,
        t: f64,
        x: &[f64],
        f: impl FnOnce(&dyn Block, &Io, &Slot) -> R,
    ) -> R {
        let s = &self.slots[b];
        let io = Io {
            t,
            u: gather(s, &self.input_map, &self.signals, &mut self.scratch_u),
            x: &x[s.states.clone()],
            d: &self.d[s.discrete.clone()],
        };
        f(&*self.blocks[b], &io, s)
    }

    /// Block `b`'s residuals (`constraint`) or recomputed outputs at (t, x), into scratch:
    /// the signals are left alone. Returns them and where its outputs live.
    #[inline(always)]
    pub fn trial(&mut self, b: usize, t: f64, x: &[f64], constraint: bool) -> (&[f64], &[f64]) {
        let s = &self.slots[b];
        let io = Io {
            t,
            u: gather(s, &self.input_map, &self.signals, &mut self.scratch_u),
            x: &x[s.states.clone()],
            d: &self.d[s.discrete.clone()],
        };
        let y = &mut self.scratch_y[..s.outputs.len()];
        if constraint {
            self.blocks[b].residuals(&io, y);
        } else {
            self.blocks[b].outputs(&io, y);
        }
        (y, &self.signals[s.outputs.clone()])
    }

    /// Runs `f` on block `b` with its inputs and its continuous and discrete states, for
    /// it to change them (sample hits, events, accepted steps).
    pub fn update(
        &mut self,
        b: usize,
        t: f64,
        x: &mut [f64],
        f: impl FnOnce(&mut dyn Block, f64, &[f64], &mut [f64], &mut [f64]),
    ) {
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
}
