//! The small API every block sees. A block declares its ports, states and events in a
//! [`BlockSpec`] and computes outputs and derivatives from an [`Io`] view. It knows
//! nothing of solvers, graphs or files.

use crate::units::Quantity;

/// One typed port of a block: its name, quantity (which gives its SI unit) and meaning.
#[derive(Clone, Debug, PartialEq)]
pub struct Port {
    pub name: String,
    pub quantity: Quantity,
    pub description: String,
    /// Inputs only: the block's outputs depend on this input at the same instant
    /// (direct feedthrough). Such inputs order the evaluation and form algebraic loops.
    pub direct: bool,
}

impl Port {
    fn new(
        name: impl Into<String>,
        quantity: Quantity,
        description: impl Into<String>,
        direct: bool,
    ) -> Self {
        Port {
            name: name.into(),
            quantity,
            description: description.into(),
            direct,
        }
    }
}

/// One continuous state, with the quantity that scales its tolerance.
#[derive(Clone, Debug, PartialEq)]
pub struct StateDecl {
    pub name: String,
    pub quantity: Quantity,
}

/// When a block's `update` runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SampleTime {
    /// Purely continuous: `update` is never called.
    Continuous,
    /// Discrete at a fixed period (s), first hit at t = 0; outputs are held between hits.
    Discrete(f64),
    /// `update` after every accepted solver step (history buffers, e.g. transport delay).
    EveryStep,
}

/// What a block instance looks like from outside. Built with the chained methods.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockSpec {
    pub inputs: Vec<Port>,
    pub outputs: Vec<Port>,
    pub states: Vec<StateDecl>,
    pub discrete_states: usize,
    pub zero_crossings: usize,
    pub sample_time: SampleTime,
    /// An algebraic-constraint block: its outputs are unknowns that the engine solves
    /// so that its [`Block::residuals`] vanish (a massless node: `0 = sum Q`).
    pub constraint: bool,
    /// Outputs that never change (no inputs, states or time dependence): evaluated
    /// once when the model is compiled, not at every evaluation.
    pub constant: bool,
    /// What a user should know of this block as built: a parameter choice that is legal
    /// but likely unintended (a saturation with no limits).
    pub warnings: Vec<String>,
}

impl Default for BlockSpec {
    fn default() -> Self {
        Self::new()
    }
}

impl BlockSpec {
    pub fn new() -> Self {
        BlockSpec {
            inputs: Vec::new(),
            outputs: Vec::new(),
            states: Vec::new(),
            discrete_states: 0,
            zero_crossings: 0,
            sample_time: SampleTime::Continuous,
            constraint: false,
            constant: false,
            warnings: Vec::new(),
        }
    }
    /// An input with direct feedthrough to the outputs.
    pub fn input(
        mut self,
        name: impl Into<String>,
        quantity: Quantity,
        description: impl Into<String>,
    ) -> Self {
        self.inputs
            .push(Port::new(name, quantity, description, true));
        self
    }
    /// An input that only enters derivatives or discrete updates (no feedthrough).
    pub fn input_lagged(
        mut self,
        name: impl Into<String>,
        quantity: Quantity,
        description: impl Into<String>,
    ) -> Self {
        self.inputs
            .push(Port::new(name, quantity, description, false));
        self
    }
    pub fn output(
        mut self,
        name: impl Into<String>,
        quantity: Quantity,
        description: impl Into<String>,
    ) -> Self {
        self.outputs
            .push(Port::new(name, quantity, description, false));
        self
    }
    pub fn state(mut self, name: impl Into<String>, quantity: Quantity) -> Self {
        self.states.push(StateDecl {
            name: name.into(),
            quantity,
        });
        self
    }
    pub fn discrete_states(mut self, n: usize) -> Self {
        self.discrete_states = n;
        self
    }
    pub fn zero_crossings(mut self, n: usize) -> Self {
        self.zero_crossings = n;
        self
    }
    pub fn sampled(mut self, period: f64) -> Self {
        self.sample_time = SampleTime::Discrete(period);
        self
    }
    pub fn every_step(mut self) -> Self {
        self.sample_time = SampleTime::EveryStep;
        self
    }
    pub fn constraint(mut self) -> Self {
        self.constraint = true;
        self
    }
    /// Declares the outputs constant (see [`BlockSpec::constant`]); ignored for a block
    /// with inputs, states or a sample time.
    pub fn constant(mut self) -> Self {
        self.constant = true;
        self
    }
    pub fn warning(mut self, message: impl Into<String>) -> Self {
        self.warnings.push(message.into());
        self
    }
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.inputs.iter().position(|p| p.name == name)
    }
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|p| p.name == name)
    }
}

/// What a block reads during an evaluation: time, its inputs, its continuous states
/// and its discrete states (modes, held values), all SI.
#[derive(Clone, Copy, Debug)]
pub struct Io<'a> {
    pub t: f64,
    pub u: &'a [f64],
    pub x: &'a [f64],
    pub d: &'a [f64],
}

/// A block of the library. Continuous evaluation (`outputs`, `derivatives`,
/// `zero_crossings`) takes `&self` and must not change anything: solvers call it at
/// trial points. State changes happen only in `update` (sample hits, accepted steps)
/// and `on_zero_crossing` (located events).
pub trait Block: Send + std::any::Any {
    /// The block's Rust type, as a generated kernel names it (see [`crate::kernel`]).
    /// The default is right for every block; a wrong value only makes a generated
    /// kernel refuse the model.
    fn rust_type(&self) -> &'static str {
        std::any::type_name::<Self>()
    }
    /// Initial continuous and discrete states (both zero-filled on entry).
    fn init(&self, _x: &mut [f64], _d: &mut [f64]) {}
    /// Outputs at this instant.
    fn outputs(&self, io: &Io, y: &mut [f64]);
    /// Constraint blocks only: one residual per output, zero when the outputs are right.
    fn residuals(&self, _io: &Io, _r: &mut [f64]) {}
    /// Time derivatives of the continuous states.
    fn derivatives(&self, _io: &Io, _dx: &mut [f64]) {}
    /// Event functions; the engine locates their sign changes in time.
    fn zero_crossings(&self, _io: &Io, _g: &mut [f64]) {}
    /// Called at a located sign change of event function `k` (state reset, mode switch).
    fn on_zero_crossing(&mut self, _k: usize, _t: f64, _u: &[f64], _x: &mut [f64], _d: &mut [f64]) {
    }
    /// Called at the block's sample hits ([`SampleTime::Discrete`]) or after every
    /// accepted step ([`SampleTime::EveryStep`]).
    fn update(&mut self, _t: f64, _u: &[f64], _x: &mut [f64], _d: &mut [f64]) {}
}

/// A freshly built block and its interface.
pub struct Built {
    pub spec: BlockSpec,
    pub block: Box<dyn Block>,
}

impl Built {
    pub fn new(spec: BlockSpec, block: impl Block + 'static) -> Self {
        Built {
            spec,
            block: Box::new(block),
        }
    }
}
