//! Generated evaluation kernels. A kernel is one model's evaluation schedule written out
//! as straight-line Rust that names each block's type, so that the compiler inlines the
//! blocks and resolves every buffer index when it builds the kernel: no per-block
//! dispatch, input gathering or bounds check is left at run time.
//!
//! [`crate::codegen::kernel_source`] writes a kernel (`servoscope codegen`);
//! [`Compiled::attach_kernel`] runs it in place of the interpreted schedule, once it has
//! checked that the kernel was generated for this model's structure ([`plan`]). The
//! parameter values live in the blocks, so one kernel serves every parameter set of its
//! structure (calibrations, fits).

use crate::block::Block;
use crate::compiled::{Compiled, Step};
use crate::error::Error;
use std::any::TypeId;
use std::fmt::Write;

/// A model's evaluation, generated for one structure.
pub trait Kernel: Send {
    /// The structure it was generated for (the model's [`plan`]).
    fn plan(&self) -> &'static str;
    /// The scheduled blocks' outputs at (t, x), in order, into the signal buffer `s`
    /// (the constant blocks' outputs are already there), then every block's state
    /// derivatives into `dx`: one pass, so the signals stay in registers.
    fn eval(&self, b: &Blocks, t: f64, x: &[f64], d: &[f64], s: &mut [f64], dx: &mut [f64]);
    /// The event functions at (t, x) into `g`; the signals are current.
    fn crossings(&self, b: &Blocks, t: f64, x: &[f64], d: &[f64], s: &[f64], g: &mut [f64]);
}

/// The compiled model's blocks as a kernel sees them: each by its concrete type.
pub struct Blocks<'a> {
    blocks: &'a [Box<dyn Block>],
    types: &'a [TypeId],
}

impl<'a> Blocks<'a> {
    pub(crate) fn new(blocks: &'a [Box<dyn Block>], types: &'a [TypeId]) -> Self {
        Blocks { blocks, types }
    }

    /// Block `i` as its concrete type. Panics when block `i` is not a `T`, which a kernel
    /// whose plan matches the model never asks for.
    #[inline(always)]
    pub fn get<T: Block>(&self, i: usize) -> &'a T {
        assert!(
            self.types[i] == TypeId::of::<T>(),
            "kernel: block {i} is not a {}",
            std::any::type_name::<T>()
        );
        let block: &'a dyn Block = &*self.blocks[i];
        // SAFETY: `types[i]` is the type id of `blocks[i]`'s concrete type (both come
        // from the same box, see `block_types`) and equals T's, so the trait object's
        // data pointer points to a live T borrowed for 'a.
        unsafe { &*(block as *const dyn Block as *const T) }
    }
}

/// The concrete type of each block (of the boxed value, not of the box).
pub(crate) fn block_types(blocks: &[Box<dyn Block>]) -> Vec<TypeId> {
    blocks
        .iter()
        .map(|b| {
            let any: &dyn std::any::Any = &**b;
            any.type_id()
        })
        .collect()
}

/// What a kernel depends on, one line each: buffer sizes, every block's type and buffer
/// ranges (inputs as signal slots), the evaluation order and the blocks with states.
/// Two models with the same plan evaluate with the same kernel.
pub fn plan(c: &Compiled) -> String {
    let mut p = String::new();
    let _ = writeln!(
        p,
        "states {} discrete {} signals {}",
        c.x0.len(),
        c.ev.d.len(),
        c.ev.signals.len()
    );
    for (i, (b, s)) in c.ev.blocks.iter().zip(&c.ev.slots).enumerate() {
        let _ = writeln!(
            p,
            "block {i} {} u{:?} x{:?} d{:?} y{:?}",
            b.rust_type(),
            &c.ev.input_map[s.inputs.clone()],
            s.states,
            s.discrete,
            s.outputs
        );
    }
    let order: Vec<String> = c
        .schedule
        .iter()
        .map(|step| match step {
            Step::Block(b) => b.to_string(),
            Step::Loop(l) => format!("loop{l}"),
        })
        .collect();
    let _ = writeln!(p, "schedule {}", order.join(" "));
    let _ = writeln!(p, "derivatives {:?}", c.with_states);
    let crossings: Vec<_> = c
        .with_crossings
        .iter()
        .map(|&b| &c.ev.slots[b].crossings)
        .collect();
    let _ = writeln!(p, "crossings {} {:?}", c.n_crossings, crossings);
    p
}

/// Why `c` cannot run on a generated kernel: its first algebraic loop, if it has one.
pub(crate) fn uncovered_loop(c: &Compiled) -> Option<String> {
    c.loops.first().map(|l| {
        format!(
            "generated kernels do not cover algebraic loops yet (loop: {})",
            l.names
        )
    })
}

impl Compiled {
    /// Runs `kernel` in place of the interpreted schedule from now on. Refuses a kernel
    /// generated for another structure, naming the first difference.
    pub fn attach_kernel(&mut self, kernel: Box<dyn Kernel>) -> Result<(), Error> {
        if let Some(why) = uncovered_loop(self) {
            return Err(Error::Compile(why));
        }
        let (ours, theirs) = (plan(self), kernel.plan());
        if ours != theirs {
            let mut ours = ours.lines().chain(std::iter::repeat("(nothing)"));
            let (expects, has) = theirs
                .lines()
                .chain(std::iter::once("(nothing)"))
                .map(|line| (line, ours.next().unwrap_or_default()))
                .find(|(a, b)| a != b)
                .unwrap_or_default();
            return Err(Error::Compile(format!(
                "the kernel was generated for another structure: it expects '{expects}', \
                 the model has '{has}'; regenerate it with `servoscope codegen`"
            )));
        }
        self.kernel = Some(kernel);
        self.evaluated.valid = false;
        Ok(())
    }

    /// Is a generated kernel evaluating the model?
    pub fn has_kernel(&self) -> bool {
        self.kernel.is_some()
    }
}
