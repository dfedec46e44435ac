//! ODE solvers. They see a system only through [`OdeSystem`]: no blocks, no hydraulics.
//! Each solver advances one accepted step at a time and never steps past `t_stop`,
//! so the simulation driver can stop at sample hits, data breakpoints and events.

mod control;
pub mod dense;
mod dopri5;
mod explicit;
mod rosenbrock;
#[cfg(test)]
mod testing;

pub use dopri5::Dopri5;
pub use explicit::{Explicit, Tableau};
pub use rosenbrock::Rosenbrock;

use crate::error::SimError;

/// A first-order system dx/dt = f(t, x).
pub trait OdeSystem {
    fn dim(&self) -> usize;
    /// Evaluates f; an error (non-finite value, failed algebraic loop) stops the run.
    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimError>;
}

/// Error control settings. `atol[i]` is the absolute tolerance of state i (the engine
/// scales it by the state's typical size).
#[derive(Clone, Debug, PartialEq)]
pub struct Tolerances {
    pub rtol: f64,
    pub atol: Vec<f64>,
    /// Largest step (s); fixed-step solvers use it as their step.
    pub h_max: f64,
    /// Smallest step before giving up (s).
    pub h_min: f64,
}

/// The structural pattern of df/dx: `rows[j]` lists the derivatives that can depend on
/// state `j`; `groups` partition the states so that no derivative depends on a state of
/// another group (each is one diagonal block of the Jacobian).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JacobianStructure {
    pub groups: Vec<Vec<usize>>,
    pub rows: Vec<Vec<usize>>,
}

impl JacobianStructure {
    /// Columns that can be evaluated together (no derivative depends on two of them),
    /// greedily, widest columns first: each colour costs one model evaluation.
    pub fn colours(&self) -> Vec<Vec<usize>> {
        let n = self.rows.len();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by_key(|&j| std::cmp::Reverse(self.rows[j].len()));
        let mut colours: Vec<(Vec<usize>, Vec<bool>)> = Vec::new();
        for j in order {
            let rows = &self.rows[j];
            match colours
                .iter_mut()
                .find(|(_, used)| rows.iter().all(|&i| !used[i]))
            {
                Some((cols, used)) => {
                    cols.push(j);
                    rows.iter().for_each(|&i| used[i] = true);
                }
                None => {
                    let mut used = vec![false; n];
                    rows.iter().for_each(|&i| used[i] = true);
                    colours.push((vec![j], used));
                }
            }
        }
        colours.into_iter().map(|(cols, _)| cols).collect()
    }
}

/// A one-step method.
pub trait Stepper: Send {
    fn name(&self) -> &'static str;
    /// Forget step history after a discontinuity (event, sample hit); the next step
    /// starts afresh from the state the caller passes.
    fn reset(&mut self);
    /// Tells the solver the structure of df/dx. Solvers that use a Jacobian exploit it;
    /// the others ignore it. An inconsistent structure is ignored (dense Jacobian).
    fn set_structure(&mut self, _structure: &JacobianStructure) {}
    /// Takes one accepted step from `t` (never beyond `t_stop`), updating `x` in place,
    /// and returns the new time. Errors: [`SimError::StepTooSmall`] naming the state
    /// (by index, as `"#i"`) with the largest error, or an error of the system.
    fn step(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        x: &mut [f64],
        t_stop: f64,
    ) -> Result<f64, SimError>;
    /// Whether this solver adapts its step to an error estimate.
    fn adaptive(&self) -> bool;
    /// A fixed-step explicit method's stability polynomial R(z) (coefficients from z^0):
    /// one step of x' = λx multiplies x by R(hλ). `None` for the others, whose error
    /// control or implicit stages keep them stable.
    fn stability_polynomial(&self) -> Option<Vec<f64>> {
        None
    }
}

/// Builds a solver by name: `stiff`/`rodas4`, `dopri5`, `euler`, `heun`, `rk4`, `bs3`.
pub fn by_name(name: &str, n: usize, tol: &Tolerances) -> Option<Box<dyn Stepper>> {
    Some(match name {
        "stiff" | "rodas4" => Box::new(Rosenbrock::new(n, tol.clone())),
        "dopri5" => Box::new(Dopri5::new(n, tol.clone())),
        _ => Box::new(Explicit::new(explicit_tableau(name)?, n, tol.h_max)),
    })
}

/// The tableau of the fixed-step explicit solver `name`; `None` for the others.
pub fn explicit_tableau(name: &str) -> Option<Tableau> {
    Some(match name {
        "euler" => Tableau::euler(),
        "heun" => Tableau::heun(),
        "rk4" => Tableau::rk4(),
        "bs3" => Tableau::bs3(),
        _ => return None,
    })
}

/// Solver names accepted by [`by_name`].
pub const SOLVER_NAMES: [&str; 6] = ["stiff", "dopri5", "euler", "heun", "rk4", "bs3"];
