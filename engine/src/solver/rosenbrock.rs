//! Rosenbrock stiff solver (placeholder, being written).
use super::{OdeSystem, Stepper, Tolerances};
use crate::error::SimError;
pub struct Rosenbrock;
impl Rosenbrock {
    pub fn new(_n: usize, _t: Tolerances) -> Self {
        Rosenbrock
    }
}
impl Stepper for Rosenbrock {
    fn name(&self) -> &'static str {
        "stiff"
    }
    fn reset(&mut self) {}
    fn step(
        &mut self,
        _s: &mut dyn OdeSystem,
        _t: f64,
        _x: &mut [f64],
        _ts: f64,
    ) -> Result<f64, SimError> {
        unimplemented!()
    }
    fn adaptive(&self) -> bool {
        true
    }
}
