//! Test systems, closed-form solutions and a driver shared by the solver tests.

use super::{OdeSystem, Stepper, Tolerances};
use crate::error::SimError;

/// A system given by a closure; counts its evaluations.
pub struct FnSys<F> {
    n: usize,
    f: F,
    pub evals: usize,
}

impl<F: FnMut(f64, &[f64], &mut [f64])> FnSys<F> {
    pub fn new(n: usize, f: F) -> Self {
        FnSys { n, f, evals: 0 }
    }
}

impl<F: FnMut(f64, &[f64], &mut [f64])> OdeSystem for FnSys<F> {
    fn dim(&self) -> usize {
        self.n
    }
    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimError> {
        self.evals += 1;
        (self.f)(t, x, dx);
        Ok(())
    }
}

/// Tolerances with the same `atol` for all `n` states, no maximum step.
pub fn tol(rtol: f64, atol: f64, n: usize) -> Tolerances {
    Tolerances {
        rtol,
        atol: vec![atol; n],
        h_max: f64::INFINITY,
        h_min: 1e-12,
    }
}

/// Steps from `t0` to `t1`, checking that every step advances, never passes `t1` and
/// that `t1` is hit exactly. Returns the number of steps.
pub fn run(
    s: &mut dyn Stepper,
    sys: &mut dyn OdeSystem,
    x: &mut [f64],
    t0: f64,
    t1: f64,
) -> Result<usize, SimError> {
    let mut t = t0;
    let mut steps = 0;
    while t < t1 {
        let t_new = s.step(sys, t, x, t1)?;
        assert!(
            t_new > t && t_new <= t1,
            "step {t} -> {t_new} (t_stop {t1})"
        );
        t = t_new;
        steps += 1;
    }
    assert_eq!(t, t1);
    Ok(steps)
}

/// Max error of tau x' = 1 - x (tau = 0.1 s, x(0) = 0) against 1 - exp(-t/tau),
/// checked at stops every 50 ms up to 0.5 s.
pub fn lag_error(s: &mut dyn Stepper) -> f64 {
    let tau = 0.1;
    let mut sys = FnSys::new(1, |_t, x, dx| dx[0] = (1.0 - x[0]) / tau);
    let mut x = [0.0];
    let mut err: f64 = 0.0;
    for i in 0..10 {
        let (t0, t1) = (0.05 * i as f64, 0.05 * (i + 1) as f64);
        run(s, &mut sys, &mut x, t0, t1).unwrap();
        err = err.max((x[0] - (1.0 - (-t1 / tau).exp())).abs());
    }
    err
}

/// Position and velocity of x'' + 2 zeta w x' + w^2 x = 0, x(0) = 1, x'(0) = 0.
pub fn oscillator_exact(w: f64, zeta: f64, t: f64) -> [f64; 2] {
    let wd = w * (1.0 - zeta * zeta).sqrt();
    let decay = (-zeta * w * t).exp();
    let (s, c) = (wd * t).sin_cos();
    [decay * (c + zeta * w / wd * s), -decay * w * w / wd * s]
}

/// Max error (scaled by the amplitudes 1 and w) of the oscillator over `t_end`.
pub fn oscillator_error(s: &mut dyn Stepper, w: f64, zeta: f64, t_end: f64) -> f64 {
    let mut sys = FnSys::new(2, |_t, x, dx| {
        dx[0] = x[1];
        dx[1] = -w * w * x[0] - 2.0 * zeta * w * x[1];
    });
    let mut x = [1.0, 0.0];
    let mut err: f64 = 0.0;
    let stops = 20;
    for i in 0..stops {
        let t0 = t_end * i as f64 / stops as f64;
        let t1 = t_end * (i + 1) as f64 / stops as f64;
        run(s, &mut sys, &mut x, t0, t1).unwrap();
        let e = oscillator_exact(w, zeta, t1);
        err = err.max((x[0] - e[0]).abs()).max((x[1] - e[1]).abs() / w);
    }
    err
}

/// Undamped oscillator, w = 2 pi rad/s, five periods.
pub fn undamped_error(s: &mut dyn Stepper) -> f64 {
    oscillator_error(s, 2.0 * std::f64::consts::PI, 0.0, 5.0)
}

/// Damped oscillator, w = 2 pi rad/s, zeta = 0.1, three periods.
pub fn damped_error(s: &mut dyn Stepper) -> f64 {
    oscillator_error(s, 2.0 * std::f64::consts::PI, 0.1, 3.0)
}

/// Integrates x' = -x from 0 to 1 in pieces with irregular stops (t_stop must be hit
/// exactly, which [`run`] checks), with a reset() at every stop, and checks the result.
pub fn check_t_stop_and_reset(s: &mut dyn Stepper, bound: f64) {
    let mut sys = FnSys::new(1, |_t, x, dx| dx[0] = -x[0]);
    let mut x = [1.0];
    let stops = [0.0, 0.1, 0.1 + 1e-7, 0.37, 0.5, 0.999, 1.0];
    for w in stops.windows(2) {
        run(s, &mut sys, &mut x, w[0], w[1]).unwrap();
        s.reset();
    }
    let e = (x[0] - (-1f64).exp()).abs();
    assert!(e < bound, "{}: error {e:e} after resets", s.name());
    // A step asked to go nowhere stays put.
    assert_eq!(s.step(&mut sys, 1.0, &mut x, 1.0).unwrap(), 1.0);
}

/// x' = x^2 (blows up at t = 1) beside a tame x' = -x: integrating to t = 2 must fail
/// with StepTooSmall naming state #0, near t = 1 (the numerical pole lags the true one
/// by the accumulated error, so the failure may come just after t = 1).
pub fn check_blow_up(s: &mut dyn Stepper) {
    let mut sys = FnSys::new(2, |_t, x, dx| {
        dx[0] = x[0] * x[0];
        dx[1] = -x[1];
    });
    let mut x = [1.0, 1.0];
    match run(s, &mut sys, &mut x, 0.0, 2.0) {
        Err(SimError::StepTooSmall { t, state, .. }) => {
            assert_eq!(state, "#0");
            assert!((t - 1.0).abs() < 1e-3, "t = {t}");
        }
        other => panic!("{}: expected StepTooSmall, got {other:?}", s.name()),
    }
    assert!(x.iter().all(|v| v.is_finite()));
}

/// A right-hand side that turns NaN past x = 0.5 (in state #1): the NaN steps must be
/// rejected, never accepted, until the step is too small.
pub fn check_nan_rejected(s: &mut dyn Stepper) {
    let mut sys = FnSys::new(2, |_t, x, dx| {
        dx[0] = -x[0];
        dx[1] = if x[1] <= 0.5 { 1.0 } else { f64::NAN };
    });
    let mut x = [1.0, 0.0];
    match run(s, &mut sys, &mut x, 0.0, 1.0) {
        Err(SimError::StepTooSmall { t, state, .. }) => {
            assert_eq!(state, "#1");
            assert!((t - 0.5).abs() < 1e-6, "t = {t}");
        }
        other => panic!("{}: expected StepTooSmall, got {other:?}", s.name()),
    }
    assert!(x.iter().all(|v| v.is_finite()));
}
