//! Dormand-Prince 5(4): explicit Runge-Kutta with error control, for non-stiff models.
//!
//! Seven stages, the last one at the new point (first same as last: six evaluations per
//! accepted step), local extrapolation (the fifth-order result is kept).

use super::control::{
    add_comb, clip_step, initial_step, lin_comb, step_too_small, Controller, Settings,
};
use super::{OdeSystem, Stepper, Tolerances};
use crate::error::SimError;

const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [&[f64]; 7] = [
    &[],
    &[1.0 / 5.0],
    &[3.0 / 40.0, 9.0 / 40.0],
    &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
    &[
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
    ],
    &[
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
    ],
    &[
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// Fifth-order minus fourth-order weights: the error estimate.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];
/// PI weight of the controller (Hairer's value for this pair).
const BETA: f64 = 0.04;

/// Dormand-Prince 5(4) with step-size control.
pub struct Dopri5 {
    set: Settings,
    /// Stage derivatives; `k[0]` is f at the step start.
    k: [Vec<f64>; 7],
    /// Stage state, ending as the new state.
    y: Vec<f64>,
    /// Error estimate.
    err: Vec<f64>,
    /// The time at which `k[0]` holds f(t, x) of the state left by the last step.
    fsal: Option<f64>,
    /// Step to try next; `None` chooses one automatically.
    h_next: Option<f64>,
    ctrl: Controller,
}

impl Dopri5 {
    /// A solver for `n` states.
    pub fn new(n: usize, tol: Tolerances) -> Self {
        Dopri5 {
            set: Settings::new(&tol, n),
            k: std::array::from_fn(|_| vec![0.0; n]),
            y: vec![0.0; n],
            err: vec![0.0; n],
            fsal: None,
            h_next: None,
            ctrl: Controller::new(4, BETA),
        }
    }

    /// Computes stages 2..7 for step `h` from `(t, x)` (stage 1 is in `k[0]`), leaving
    /// the new state in `y` and the error estimate in `err`.
    fn stages(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        x: &[f64],
        h: f64,
    ) -> Result<(), SimError> {
        for i in 1..7 {
            let (done, rest) = self.k.split_at_mut(i);
            lin_comb(&mut self.y, x, h, A[i], done);
            sys.rhs(t + C[i] * h, &self.y, &mut rest[0])?;
        }
        self.err.fill(0.0);
        add_comb(&mut self.err, h, &E, &self.k);
        Ok(())
    }
}

impl Stepper for Dopri5 {
    fn name(&self) -> &'static str {
        "dopri5"
    }

    /// Drops the stored derivative and step size: the next step starts with an
    /// automatic initial step.
    fn reset(&mut self) {
        self.fsal = None;
        self.h_next = None;
        self.ctrl.reset();
    }

    fn step(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        x: &mut [f64],
        t_stop: f64,
    ) -> Result<f64, SimError> {
        if t_stop.partial_cmp(&t) != Some(std::cmp::Ordering::Greater) {
            // Nothing to do (also for a NaN t_stop).
            return Ok(t);
        }
        if self.fsal != Some(t) {
            sys.rhs(t, x, &mut self.k[0])?;
        }
        let mut h = match self.h_next {
            Some(h) => h,
            None => {
                let (k0, scratch) = self.k.split_at_mut(1);
                let (a, b) = scratch.split_at_mut(1);
                initial_step(sys, &self.set, 5, t, x, &k0[0], &mut a[0], &mut b[0])?
            }
        };
        loop {
            let (h_try, t_new) = clip_step(h, t, t_stop, self.set.h_max);
            self.stages(sys, t, x, h_try)?;
            let norm = self.set.error_norm(&self.err, x, &self.y);
            if norm.value <= 1.0 {
                x.copy_from_slice(&self.y);
                self.k.swap(0, 6);
                self.fsal = Some(t_new);
                let mut next = h_try * self.ctrl.accepted(norm.value);
                if h_try < h {
                    // Shortened to land on t_stop: the shortening says nothing of the
                    // step the dynamics allow.
                    next = next.max(h);
                }
                self.h_next = Some(next.max(self.set.h_min).min(self.set.h_max));
                return Ok(t_new);
            }
            h = h_try * self.ctrl.rejected(norm.value);
            if h < self.set.h_floor(t) {
                return Err(step_too_small(t, h, norm.worst));
            }
        }
    }

    fn adaptive(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::testing::*;

    fn solver(n: usize, rtol: f64) -> Dopri5 {
        Dopri5::new(n, tol(rtol, rtol, n))
    }

    #[test]
    fn first_order_lag() {
        let e = lag_error(&mut solver(1, 1e-6));
        assert!(e < 1e-5, "error {e:e}");
    }

    #[test]
    fn oscillators() {
        let e = undamped_error(&mut solver(2, 1e-6));
        assert!(e < 1e-5, "undamped {e:e}");
        let e = damped_error(&mut solver(2, 1e-6));
        assert!(e < 1e-5, "damped {e:e}");
    }

    #[test]
    fn meets_tolerances_on_damped_oscillator() {
        for rtol in [1e-6, 1e-8] {
            let e = damped_error(&mut solver(2, rtol));
            assert!(e < 10.0 * rtol, "rtol {rtol:e}: error {e:e}");
        }
    }

    #[test]
    fn tolerance_proportionality() {
        // Tighter tolerance, smaller error and more steps.
        let e6 = damped_error(&mut solver(2, 1e-6));
        let e9 = damped_error(&mut solver(2, 1e-9));
        assert!(e9 < e6 / 100.0, "{e6:e} vs {e9:e}");
    }

    #[test]
    fn respects_h_max() {
        let mut t = tol(1e-6, 1e-6, 1);
        t.h_max = 0.01;
        let mut s = Dopri5::new(1, t);
        let mut sys = FnSys::new(1, |_t, _x, dx| dx[0] = 0.0);
        let (mut t, mut x) = (0.0, [1.0]);
        let mut steps = 0;
        while t < 1.0 {
            let t_new = s.step(&mut sys, t, &mut x, 1.0).unwrap();
            assert!(t_new - t <= 0.01 * (1.0 + 1e-12), "step {}", t_new - t);
            (t, steps) = (t_new, steps + 1);
        }
        // A few steps to grow from the automatic first step of 1e-6, then 0.01.
        assert!((100..=110).contains(&steps), "{steps} steps");
    }

    #[test]
    fn lands_on_t_stop_and_continues_after_reset() {
        check_t_stop_and_reset(&mut solver(1, 1e-8), 1e-7);
    }

    #[test]
    fn blow_up_is_step_too_small() {
        check_blow_up(&mut Dopri5::new(2, tol(1e-6, 1e-6, 2)));
        check_nan_rejected(&mut Dopri5::new(2, tol(1e-6, 1e-6, 2)));
    }
}
