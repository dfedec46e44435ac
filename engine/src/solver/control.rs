//! Pieces shared by the solvers: vector combinations, the scaled error norm, the step
//! controller, the step clipping rules and the automatic first step.

use super::{OdeSystem, Tolerances};
use crate::error::SimError;

/// Safety factor of the step controller.
const SAFETY: f64 = 0.9;
/// Smallest step change factor in one step.
const FAC_MIN: f64 = 0.2;
/// Largest step change factor in one step.
const FAC_MAX: f64 = 5.0;

/// `y += h * sum_j coefs[j] * ks[j]` (zero coefficients are skipped).
#[inline]
pub(super) fn add_comb(y: &mut [f64], h: f64, coefs: &[f64], ks: &[Vec<f64>]) {
    for (&a, k) in coefs.iter().zip(ks) {
        if a != 0.0 {
            let ha = h * a;
            for (yi, ki) in y.iter_mut().zip(k) {
                *yi += ha * ki;
            }
        }
    }
}

/// `y = x + h * sum_j coefs[j] * ks[j]`; with a single nonzero coefficient (most stages
/// of the classic methods) in one pass, without copying `x` first.
#[inline]
pub(super) fn lin_comb(y: &mut [f64], x: &[f64], h: f64, coefs: &[f64], ks: &[Vec<f64>]) {
    let mut nonzero = coefs.iter().enumerate().filter(|(_, &a)| a != 0.0);
    if let (Some((j, &a)), None) = (nonzero.next(), nonzero.next()) {
        let ha = h * a;
        for ((yi, xi), kj) in y.iter_mut().zip(x).zip(&ks[j]) {
            *yi = xi + ha * kj;
        }
        return;
    }
    y.copy_from_slice(x);
    add_comb(y, h, coefs, ks);
}

/// Settings of an adaptive solver, with `atol` expanded to one value per state.
#[derive(Clone, Debug)]
pub(super) struct Settings {
    pub rtol: f64,
    pub atol: Vec<f64>,
    pub h_max: f64,
    pub h_min: f64,
}

impl Settings {
    /// Expands `tol` for `n` states; a shorter `atol` is padded with its last value.
    pub fn new(tol: &Tolerances, n: usize) -> Self {
        let pad = tol.atol.last().copied().unwrap_or(1e-6);
        let atol = (0..n)
            .map(|i| tol.atol.get(i).copied().unwrap_or(pad))
            .collect();
        Settings {
            rtol: tol.rtol,
            atol,
            h_max: tol.h_max,
            h_min: tol.h_min,
        }
    }

    /// Scaled RMS norm of the error estimate `err` of a step from `x0` to `x1`:
    /// `sqrt(mean_i (err_i / (atol_i + rtol * max(|x0_i|, |x1_i|)))^2)`.
    pub fn error_norm(&self, err: &[f64], x0: &[f64], x1: &[f64]) -> Norm {
        let mut sum = 0.0;
        let mut worst = (0, -1.0);
        for (i, ((e, a), b)) in err.iter().zip(x0).zip(x1).enumerate() {
            let s = (e / (self.atol[i] + self.rtol * a.abs().max(b.abs()))).abs();
            if !s.is_finite() {
                return Norm::rejected(i);
            }
            if s > worst.1 {
                worst = (i, s);
            }
            sum += s * s;
        }
        let value = if err.is_empty() {
            0.0
        } else {
            (sum / err.len() as f64).sqrt()
        };
        Norm {
            value,
            worst: worst.0,
        }
    }

    /// Smallest step allowed at `t`: `h_min`, or what still changes `t` in floating point.
    pub fn h_floor(&self, t: f64) -> f64 {
        self.h_min.max(16.0 * f64::EPSILON * t.abs())
    }
}

/// A scaled error norm and the state with the largest scaled error.
#[derive(Clone, Copy, Debug)]
pub(super) struct Norm {
    pub value: f64,
    pub worst: usize,
}

impl Norm {
    /// The norm of a step that must be rejected (non-finite error, singular matrix).
    pub fn rejected(worst: usize) -> Self {
        Norm {
            value: f64::INFINITY,
            worst,
        }
    }
}

/// The error returned when the step falls below the floor, naming state `#worst`.
pub(super) fn step_too_small(t: f64, h: f64, worst: usize) -> SimError {
    SimError::StepTooSmall {
        t,
        h,
        state: format!("#{worst}"),
    }
}

/// Step actually taken from `t` for a wanted step `h`: at most `h_max`, and shortened to
/// land exactly on `t_stop` when it would pass it or leave only a sliver before it.
/// Returns the step and the new time.
pub(super) fn clip_step(h: f64, t: f64, t_stop: f64, h_max: f64) -> (f64, f64) {
    let h = h.min(h_max);
    if t_stop - t < h * (1.0 + 1e-9) {
        (t_stop - t, t_stop)
    } else {
        (h, t + h)
    }
}

/// Standard step-size controller with optional PI term (Hairer's dopri5 form):
/// `fac = 0.9 * err^-(k - 0.75 beta) * err_old^beta`, bounded to 0.2..5, and no growth
/// right after a rejection.
#[derive(Clone, Debug)]
pub(super) struct Controller {
    /// 1 / (order of the error estimate + 1).
    expo: f64,
    beta: f64,
    err_old: f64,
    rejected: bool,
}

impl Controller {
    /// A controller for an error estimate of local order `order + 1` with PI weight `beta`.
    pub fn new(order: u32, beta: f64) -> Self {
        Controller {
            expo: 1.0 / (order as f64 + 1.0),
            beta,
            err_old: 1e-4,
            rejected: false,
        }
    }

    /// Forgets the error history.
    pub fn reset(&mut self) {
        self.err_old = 1e-4;
        self.rejected = false;
    }

    /// Step factor after an accepted step with error norm `err <= 1`.
    pub fn accepted(&mut self, err: f64) -> f64 {
        let e = self.expo - 0.75 * self.beta;
        let mut fac = SAFETY * err.powf(-e) * self.err_old.powf(self.beta);
        fac = fac.clamp(FAC_MIN, FAC_MAX);
        if self.rejected {
            fac = fac.min(1.0);
        }
        self.err_old = err.max(1e-4);
        self.rejected = false;
        fac
    }

    /// Step factor after a rejected step (`err > 1`, possibly infinite).
    pub fn rejected(&mut self, err: f64) -> f64 {
        self.rejected = true;
        (SAFETY * err.powf(-self.expo)).clamp(FAC_MIN, 1.0)
    }
}

/// Hairer's automatic first step (Solving ODEs I, II.4): from the sizes of `x`, `f0` and an
/// estimate of the second derivative, the step whose local error of a method of `order`
/// is about the tolerance. Uses `y` and `fy` as scratch; costs one evaluation of `sys`.
#[allow(clippy::too_many_arguments)]
pub(super) fn initial_step(
    sys: &mut dyn OdeSystem,
    set: &Settings,
    order: u32,
    t: f64,
    x: &[f64],
    f0: &[f64],
    y: &mut [f64],
    fy: &mut [f64],
) -> Result<f64, SimError> {
    let n = x.len();
    let scale = |i: usize| set.atol[i] + set.rtol * x[i].abs();
    let d0 = rms(n, |i| x[i] / scale(i));
    let d1 = rms(n, |i| f0[i] / scale(i));
    let mut h0 = if d0 < 1e-5 || d1 < 1e-5 || !d1.is_finite() {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    h0 = h0.min(set.h_max);
    for i in 0..x.len() {
        y[i] = x[i] + h0 * f0[i];
    }
    sys.rhs(t + h0, y, fy)?;
    let d2 = rms(n, |i| (fy[i] - f0[i]) / scale(i)) / h0;
    let der = d1.max(d2);
    let h1 = if !der.is_finite() {
        h0
    } else if der <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / der).powf(1.0 / order as f64)
    };
    Ok((100.0 * h0).min(h1).min(set.h_max).max(set.h_floor(t)))
}

/// Root mean square of `v(0), ..., v(n - 1)` (0 when `n == 0`).
fn rms(n: usize, v: impl Fn(usize) -> f64) -> f64 {
    if n == 0 {
        return 0.0;
    }
    ((0..n).map(|i| v(i).powi(2)).sum::<f64>() / n as f64).sqrt()
}
