//! Stability of the fixed-step explicit solvers (Hairer & Wanner, Solving ODEs II, IV.2).
//!
//! One step h of x' = λx multiplies x by R(hλ), the method's stability polynomial. Near a
//! point the model behaves as x' = J x with J = df/dx, so a step is stable where
//! |R(hλ)| ≤ 1 for every eigenvalue λ of J with Re λ < 0 (a decaying mode). Modes with
//! Re λ ≥ 0 grow or persist in the model itself and set no limit.

use crate::compiled::Compiled;
use crate::error::SimError;
use nalgebra::{Complex, DMatrix};

/// Relative step of the central differences.
const REL_STEP: f64 = 1e-6;

/// The eigenvalues of df/dx at a point: the model's modes there.
#[derive(Clone, Debug, Default)]
pub struct Modes {
    pub eigenvalues: Vec<Complex<f64>>,
}

/// The decaying mode that limits a method's step, and that limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepLimit {
    /// The largest stable step h (s).
    pub h: f64,
    pub eigenvalue: Complex<f64>,
}

impl Modes {
    /// The modes of `model` at (t, x), with the inputs and discrete states it holds now.
    /// The model is left evaluated at (t, x).
    pub fn at(model: &mut Compiled, t: f64, x: &[f64]) -> Result<Modes, SimError> {
        if x.is_empty() {
            return Ok(Modes::default());
        }
        let j = jacobian(model, t, x)?;
        let eigenvalues = j.complex_eigenvalues().iter().copied().collect();
        Ok(Modes { eigenvalues })
    }

    fn decaying(&self) -> impl Iterator<Item = Complex<f64>> + '_ {
        self.eigenvalues.iter().copied().filter(|l| l.re < 0.0)
    }

    /// The decaying mode of largest |λ|; its time constant is 1/|λ|.
    pub fn fastest(&self) -> Option<Complex<f64>> {
        self.decaying().max_by(|a, b| a.norm().total_cmp(&b.norm()))
    }

    /// The largest step stable for every decaying mode, for the method of `poly`.
    pub fn stable_step(&self, poly: &[f64]) -> Option<StepLimit> {
        self.decaying()
            .map(|eigenvalue| StepLimit {
                h: stable_step(poly, eigenvalue),
                eigenvalue,
            })
            .min_by(|a, b| a.h.total_cmp(&b.h))
    }

    /// The decaying mode that a step `h` of the method amplifies most, with its
    /// factor |R(hλ)| per step (> 1: the method, not the model, makes it grow).
    pub fn most_amplified(&self, poly: &[f64], h: f64) -> Option<(Complex<f64>, f64)> {
        self.decaying()
            .map(|l| (l, amplification(poly, l * h)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }
}

/// How far beyond its quantity's typical size a state of an explicit run may grow before
/// the run is taken to have diverged (a pressure of 1e16 Pa, a position of 1e6 m).
const DIVERGED: f64 = 1e9;

/// By how much a method may amplify a decaying mode over a whole run before the run is
/// refused at its start.
const REFUSED_GROWTH: f64 = 1e3;

/// Watches a fixed-step explicit run: refuses a step that is unstable where the run
/// starts, and stops a run that diverges, with the step the fastest mode allows.
pub struct ExplicitGuard {
    pub solver: &'static str,
    pub poly: Vec<f64>,
    pub h: f64,
}

impl ExplicitGuard {
    /// Refuses the run when the step grows a decaying mode of (t, x) by more than
    /// [`REFUSED_GROWTH`] over `span` seconds.
    pub fn check_start(
        &self,
        model: &mut Compiled,
        t: f64,
        x: &[f64],
        span: f64,
    ) -> Result<(), SimError> {
        let modes = Modes::at(model, t, x)?;
        let Some((lambda, factor)) = modes.most_amplified(&self.poly, self.h) else {
            return Ok(());
        };
        let steps = (span / self.h).ceil().max(1.0);
        if factor <= 1.0 || steps * factor.ln() <= REFUSED_GROWTH.ln() {
            return Ok(());
        }
        Err(SimError::Unstable {
            t,
            message: format!(
                "{} with a step of {:e} s is unstable for this model: its mode {} grows \
                 {factor:.3e}x per step; {}",
                self.solver,
                self.h,
                describe(lambda),
                self.advice(&modes, Some(lambda))
            ),
        })
    }

    /// Stops the run when a state is not finite or far beyond any physical size; the
    /// advice comes from the modes at the step's start (t0, x0).
    pub fn check_step(
        &self,
        model: &mut Compiled,
        (t0, x0): (f64, &[f64]),
        t: f64,
        x: &[f64],
    ) -> Result<(), SimError> {
        let scales = model.state_scales();
        // A branch-free pass (NaN fails the comparison too); the search for the state
        // to name runs only once one is out.
        let within = x
            .iter()
            .zip(scales)
            .fold(true, |ok, (x, s)| ok & (x.abs() <= DIVERGED * s));
        if within {
            return Ok(());
        }
        let out_of_bounds = |i: usize| !x[i].is_finite() || x[i].abs() > DIVERGED * scales[i];
        let Some(i) = (0..x.len()).find(|&i| out_of_bounds(i)) else {
            return Ok(());
        };
        let symptom = format!("state '{}' reached {:e}", model.state_names()[i], x[i]);
        Err(self.diverged(model, (t0, x0), t, &symptom))
    }

    /// A failure inside the step (a non-finite derivative) told as divergence.
    pub fn explain(&self, model: &mut Compiled, (t0, x0): (f64, &[f64]), e: SimError) -> SimError {
        match e {
            SimError::NonFinite { t, .. } => {
                let symptom = e.to_string();
                let symptom = symptom.split_once(": ").map_or(&*symptom, |(_, s)| s);
                self.diverged(model, (t0, x0), t, symptom)
            }
            other => other,
        }
    }

    fn diverged(
        &self,
        model: &mut Compiled,
        (t0, x0): (f64, &[f64]),
        t: f64,
        symptom: &str,
    ) -> SimError {
        let advice = match Modes::at(model, t0, x0) {
            Ok(modes)
                if modes
                    .most_amplified(&self.poly, self.h)
                    .is_some_and(|m| m.1 > 1.0) =>
            {
                self.advice(&modes, None)
            }
            Ok(_) => "the step is stable for every decaying mode there, so the model itself \
                      grows: check its parameters and the signs of its feedback"
                .into(),
            Err(_) => "use the stiff solver (--solver stiff) or a smaller step".into(),
        };
        SimError::Unstable {
            t,
            message: format!(
                "the {} run with a step of {:e} s diverged: {symptom}; {advice}",
                self.solver, self.h
            ),
        }
    }

    /// The stiff solver, or the largest stable step and the mode that sets it (unless
    /// that is `named`, the mode the message has named already).
    fn advice(&self, modes: &Modes, named: Option<Complex<f64>>) -> String {
        match modes.stable_step(&self.poly) {
            Some(limit) => {
                let by = if named == Some(limit.eigenvalue) {
                    String::new()
                } else {
                    format!(", set by the mode {}", describe(limit.eigenvalue))
                };
                format!(
                    "use the stiff solver (--solver stiff), or a step of at most {:.3e} s{by}",
                    limit.h
                )
            }
            None => "use the stiff solver (--solver stiff) or a smaller step".into(),
        }
    }
}

/// "λ = -4.3e5 ± 2.1e5i 1/s (time constant 2.1e-6 s)".
pub fn describe(lambda: Complex<f64>) -> String {
    let value = if lambda.im.abs() > 1e-9 * lambda.norm() {
        format!("{:.3e} ± {:.3e}i", lambda.re, lambda.im.abs())
    } else {
        format!("{:.3e}", lambda.re)
    };
    format!(
        "λ = {value} 1/s (time constant {:.3e} s)",
        1.0 / lambda.norm()
    )
}

/// J = df/dx at (t, x) by central differences, each step scaled by its state's size.
pub fn jacobian(model: &mut Compiled, t: f64, x: &[f64]) -> Result<DMatrix<f64>, SimError> {
    let n = x.len();
    let scales = model.state_scales().to_vec();
    let mut j = DMatrix::zeros(n, n);
    let (mut xp, mut f_plus, mut f_minus) = (x.to_vec(), vec![0.0; n], vec![0.0; n]);
    for c in 0..n {
        let h = REL_STEP * x[c].abs().max(scales[c]);
        xp[c] = x[c] + h;
        model.derivatives(t, &xp, &mut f_plus)?;
        xp[c] = x[c] - h;
        model.derivatives(t, &xp, &mut f_minus)?;
        xp[c] = x[c];
        for r in 0..n {
            j[(r, c)] = (f_plus[r] - f_minus[r]) / (2.0 * h);
        }
    }
    model.derivatives(t, x, &mut f_plus)?;
    Ok(j)
}

/// |R(z)|, by Horner's rule on the coefficients from z^0.
pub fn amplification(poly: &[f64], z: Complex<f64>) -> f64 {
    poly.iter()
        .rev()
        .fold(Complex::new(0.0, 0.0), |acc, &c| acc * z + c)
        .norm()
}

/// The largest h with |R(hλ)| ≤ 1 on the whole segment from 0 to hλ (Re λ < 0): a scan
/// along the ray for its first exit from the stability region, then bisection.
pub fn stable_step(poly: &[f64], lambda: Complex<f64>) -> f64 {
    // An explicit method of s stages is stable on at most [-2s², 0] of the real axis.
    let s = poly.len().saturating_sub(1).max(1) as f64;
    let r_max = 2.0 * s * s + 1.0;
    let dir = lambda / lambda.norm();
    let stable = |r: f64| amplification(poly, dir * r) <= 1.0;
    const SCAN: usize = 4000;
    let (mut lo, mut hi) = (0.0, r_max);
    for k in 1..=SCAN {
        let r = r_max * k as f64 / SCAN as f64;
        if !stable(r) {
            hi = r;
            break;
        }
        lo = r;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo / lambda.norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::Tableau;

    #[test]
    fn real_axis_limits_are_the_textbook_ones() {
        // Euler 2, Heun 2, RK3 2.5127, RK4 2.7853 on the negative real axis.
        for (tab, r) in [
            (Tableau::euler(), 2.0),
            (Tableau::heun(), 2.0),
            (Tableau::bs3(), 2.512_745),
            (Tableau::rk4(), 2.785_294),
        ] {
            let h = stable_step(&tab.stability_polynomial(), Complex::new(-1e4, 0.0));
            assert!((h * 1e4 - r).abs() < 1e-5, "{}: {}", tab.name, h * 1e4);
        }
    }

    #[test]
    fn a_lightly_damped_mode_limits_euler_by_its_damping() {
        // |1 + hλ| ≤ 1  ⇔  h ≤ -2 Re λ / |λ|².
        let l = Complex::new(-10.0, 1000.0);
        let h = stable_step(&Tableau::euler().stability_polynomial(), l);
        let want = 20.0 / l.norm_sqr();
        assert!((h / want - 1.0).abs() < 1e-9, "{h} vs {want}");
        // RK4's region holds the imaginary axis up to |z| = 2√2 and bulges a little
        // beyond it to the left: the limit lies on the boundary |R| = 1, just past 2√2.
        let rk4 = Tableau::rk4().stability_polynomial();
        let h4 = stable_step(&rk4, l);
        assert!((amplification(&rk4, l * h4) - 1.0).abs() < 1e-9);
        assert!(amplification(&rk4, l * h4 * 1.001) > 1.0);
        let r = h4 * l.norm();
        assert!(r > 2.0 * 2f64.sqrt() && r < 2.9, "{r}");
    }
}
