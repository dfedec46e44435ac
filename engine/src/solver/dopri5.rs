//! Dormand-Prince 5(4) (placeholder, being written).
use super::{OdeSystem, Stepper, Tolerances};
use crate::error::SimError;
pub struct Dopri5;
impl Dopri5 {
    pub fn new(_n: usize, _t: Tolerances) -> Self {
        Dopri5
    }
}
impl Stepper for Dopri5 {
    fn name(&self) -> &'static str {
        "dopri5"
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
