//! Fixed-step explicit Runge-Kutta methods (placeholder, being written).
use super::{OdeSystem, Stepper};
use crate::error::SimError;

pub struct Tableau;
impl Tableau {
    pub fn euler() -> Self {
        Tableau
    }
    pub fn heun() -> Self {
        Tableau
    }
    pub fn rk4() -> Self {
        Tableau
    }
    pub fn bs3() -> Self {
        Tableau
    }
}
pub struct Explicit;
impl Explicit {
    pub fn new(_t: Tableau, _n: usize, _h: f64) -> Self {
        Explicit
    }
}
impl Stepper for Explicit {
    fn name(&self) -> &'static str {
        "explicit"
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
        false
    }
}
