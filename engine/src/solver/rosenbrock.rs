//! Rodas4, the default stiff solver.
//!
//! Rodas4 (Hairer & Wanner, *Solving ODEs II*, IV.7, coefficients of their `rodas.f`,
//! METH = 1) is a six-stage Rosenbrock method of order 4, stiffly accurate and L-stable,
//! with an embedded third-order solution for error control. Each stage solves one linear
//! system with the same matrix `I/(gamma h) - J`, so a step costs one Jacobian, one LU
//! and six evaluations of the model, with no Newton iteration that could fail to converge.
//!
//! Why a one-step method: the engine restarts the solver at every sample hit (1 kHz data
//! breakpoints, 1200 Hz controllers) and at every event. A multistep BDF method would
//! restart at order 1 with a tiny step each time; Rodas4 keeps its full order from the
//! first step after a restart, and only the step size is carried over.
//!
//! Models are non-autonomous (inputs vary with time), so the stages include the
//! `df/dt` term, by forward difference. The Jacobian is by forward differences,
//! recomputed at every step; a rejected step is retried with a smaller step and the same
//! Jacobian. Given the model's structure ([`Stepper::set_structure`]), one model
//! evaluation perturbs every state of a colour (states no derivative depends on two of),
//! and each independent group of states has its own dense LU, so independent subsystems
//! cost linearly in their number. Without it the Jacobian is dense, column by column.

use super::control::{
    add_comb, clip_step, initial_step, lin_comb, step_too_small, Controller, Norm, Settings,
};
use super::dense::{lu_factor, lu_solve};
use super::{JacobianStructure, OdeSystem, Stepper, Tolerances};
use crate::error::SimError;

const GAMMA: f64 = 0.25;
/// Stage times as fractions of the step.
const C: [f64; 6] = [0.0, 0.386, 0.21, 0.63, 1.0, 1.0];
/// Weights of the `h df/dt` term in each stage.
const D: [f64; 6] = [0.25, -0.1043, 0.1035, -0.036_200_000_000_000_23, 0.0, 0.0];
/// Stage state coefficients (row 5 gives the embedded solution, row 5 plus `k[5]` the
/// solution: stiffly accurate).
const A: [&[f64]; 6] = [
    &[],
    &[1.544],
    &[0.946_678_528_081_582_6, 0.255_701_169_898_328_4],
    &[
        3.314_825_187_068_521,
        2.896_124_015_972_201,
        0.998_641_913_997_781_7,
    ],
    &[
        1.221_224_509_226_641,
        6.019_134_481_288_629,
        12.537_083_329_320_87,
        -0.687_886_036_105_895,
    ],
    &[
        1.221_224_509_226_641,
        6.019_134_481_288_629,
        12.537_083_329_320_87,
        -0.687_886_036_105_895,
        1.0,
    ],
];
/// Coupling of the stages in the right-hand sides (divided by h).
const CC: [&[f64]; 6] = [
    &[],
    &[-5.6688],
    &[-2.430_093_356_833_875, -0.206_359_915_709_191_5],
    &[
        -0.107_352_905_815_137_5,
        -9.594_562_251_023_355,
        -20.470_286_148_096_16,
    ],
    &[
        7.496_443_313_967_647,
        -10.246_804_314_643_52,
        -33.999_903_528_199_05,
        11.708_908_932_061_6,
    ],
    &[
        8.083_246_795_921_522,
        -7.981_132_988_064_893,
        -31.521_594_328_743_71,
        16.319_305_431_231_36,
        -6.058_818_238_834_054,
    ],
];
/// PI weight of the controller (0: plain step control).
const BETA: f64 = 0.0;

/// One diagonal block of the Jacobian: the states of a group and their matrices.
struct Group {
    /// State indices, increasing.
    states: Vec<usize>,
    /// Jacobian df/dx of the group, row-major.
    jac: Vec<f64>,
    /// LU factors of `I/(gamma h) - J` of the group.
    lu: Vec<f64>,
    piv: Vec<usize>,
    /// A right-hand side gathered from the group's states.
    rhs: Vec<f64>,
}

impl Group {
    fn new(states: Vec<usize>) -> Self {
        let m = states.len();
        Group {
            states,
            jac: vec![0.0; m * m],
            lu: vec![0.0; m * m],
            piv: vec![0; m],
            rhs: vec![0.0; m],
        }
    }

    /// Solves the group's rows of `(I/(gamma h) - J) z = v` in place in `v`.
    fn solve(&mut self, v: &mut [f64]) {
        for (r, &i) in self.rhs.iter_mut().zip(&self.states) {
            *r = v[i];
        }
        lu_solve(&self.lu, self.states.len(), &self.piv, &mut self.rhs);
        for (r, &i) in self.rhs.iter().zip(&self.states) {
            v[i] = *r;
        }
    }
}

/// Rodas4 with step-size control; see the module documentation.
pub struct Rosenbrock {
    set: Settings,
    /// The diagonal blocks of the Jacobian (one holding every state by default).
    groups: Vec<Group>,
    /// Perturbation of each state in the Jacobian.
    delta: Vec<f64>,
    /// States perturbed together, one model evaluation each.
    colours: Vec<Vec<usize>>,
    /// `rows[j]`: the derivatives that can depend on state `j`.
    rows: Vec<Vec<usize>>,
    /// Each state's group and its index in it.
    local: Vec<(usize, usize)>,
    /// f at the step start.
    f0: Vec<f64>,
    /// df/dt at the step start.
    dfdt: Vec<f64>,
    /// Stage increments; `k[5]` is the error estimate.
    k: [Vec<f64>; 6],
    /// Stage state, ending as the new state.
    y: Vec<f64>,
    /// f at a stage state.
    fy: Vec<f64>,
    /// Step to try next; `None` chooses one automatically.
    h_next: Option<f64>,
    ctrl: Controller,
}

impl Rosenbrock {
    /// A solver for `n` states.
    pub fn new(n: usize, tol: Tolerances) -> Self {
        Rosenbrock {
            set: Settings::new(&tol, n),
            groups: vec![Group::new((0..n).collect())],
            delta: vec![0.0; n],
            colours: (0..n).map(|j| vec![j]).collect(),
            rows: vec![(0..n).collect(); n],
            local: (0..n).map(|i| (0, i)).collect(),
            f0: vec![0.0; n],
            dfdt: vec![0.0; n],
            k: std::array::from_fn(|_| vec![0.0; n]),
            y: vec![0.0; n],
            fy: vec![0.0; n],
            h_next: None,
            ctrl: Controller::new(3, BETA),
        }
    }

    /// Forward-difference Jacobian and df/dt at `(t, x)`, where f is `f0`: one evaluation
    /// per colour. The time perturbation stays before `t_stop` (a breakpoint may lie there).
    fn jacobian(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        x: &[f64],
        t_stop: f64,
    ) -> Result<(), SimError> {
        let sqrt_eps = f64::EPSILON.sqrt();
        self.y.copy_from_slice(x);
        for colour in &self.colours {
            for &j in colour {
                let mut typical = self.set.atol[j] / self.set.rtol;
                if !(typical.is_finite() && typical > 0.0) {
                    typical = 1.0;
                }
                self.y[j] = x[j] + sqrt_eps * x[j].abs().max(typical);
                self.delta[j] = self.y[j] - x[j];
            }
            sys.rhs(t, &self.y, &mut self.fy)?;
            for &j in colour {
                let (g, c) = self.local[j];
                let group = &mut self.groups[g];
                let m = group.states.len();
                for &i in &self.rows[j] {
                    group.jac[self.local[i].1 * m + c] = (self.fy[i] - self.f0[i]) / self.delta[j];
                }
                self.y[j] = x[j];
            }
        }
        let dt = (f64::EPSILON * t.abs().max(1e-5))
            .sqrt()
            .min(0.5 * (t_stop - t));
        let dt = (t + dt) - t;
        sys.rhs(t + dt, x, &mut self.fy)?;
        for ((d, f), f0) in self.dfdt.iter_mut().zip(&self.fy).zip(&self.f0) {
            *d = (f - f0) / dt;
        }
        Ok(())
    }

    /// Factors `I/(gamma h) - J` group by group; fails with the state of a zero pivot.
    fn factor(&mut self, h: f64) -> Result<(), usize> {
        for g in &mut self.groups {
            let m = g.states.len();
            for (l, j) in g.lu.iter_mut().zip(&g.jac) {
                *l = -j;
            }
            for i in 0..m {
                g.lu[i * m + i] += 1.0 / (GAMMA * h);
            }
            lu_factor(&mut g.lu, m, &mut g.piv).map_err(|col| g.states[col])?;
        }
        Ok(())
    }

    /// Computes the six stages of step `h`, leaving the new state in `y` and the error
    /// estimate in `k[5]`. Returns the error norm (infinite for a singular matrix).
    fn attempt(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        x: &[f64],
        h: f64,
    ) -> Result<Norm, SimError> {
        if let Err(col) = self.factor(h) {
            return Ok(Norm::rejected(col));
        }
        for i in 0..6 {
            let (done, rest) = self.k.split_at_mut(i);
            let ki = &mut rest[0];
            if i == 0 {
                ki.copy_from_slice(&self.f0);
            } else {
                lin_comb(&mut self.y, x, 1.0, A[i], done);
                sys.rhs(t + C[i] * h, &self.y, ki)?;
            }
            if D[i] != 0.0 {
                add_comb(ki, h * D[i], &[1.0], std::slice::from_ref(&self.dfdt));
            }
            add_comb(ki, 1.0 / h, CC[i], done);
            for g in &mut self.groups {
                g.solve(ki);
            }
        }
        for (y, k) in self.y.iter_mut().zip(&self.k[5]) {
            *y += k;
        }
        Ok(self.set.error_norm(&self.k[5], x, &self.y))
    }
}

impl Stepper for Rosenbrock {
    fn name(&self) -> &'static str {
        "rodas4"
    }

    /// Drops the controller's error history; keeps the last step-size suggestion
    /// (capped at `h_max`). The Jacobian is recomputed at every step anyway.
    fn reset(&mut self) {
        self.ctrl.reset();
        self.h_next = self.h_next.map(|h| h.min(self.set.h_max));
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
        sys.rhs(t, x, &mut self.f0)?;
        let mut h = match self.h_next {
            Some(h) => h,
            None => initial_step(sys, &self.set, 4, t, x, &self.f0, &mut self.y, &mut self.fy)?,
        };
        self.jacobian(sys, t, x, t_stop)?;
        loop {
            let (h_try, t_new) = clip_step(h, t, t_stop, self.set.h_max);
            let norm = self.attempt(sys, t, x, h_try)?;
            if norm.value <= 1.0 {
                x.copy_from_slice(&self.y);
                let mut next = h_try * self.ctrl.accepted(norm.value);
                if h_try < h {
                    // Shortened to land on t_stop: keep the step the dynamics allow.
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

    fn set_structure(&mut self, structure: &JacobianStructure) {
        let n = self.delta.len();
        let mut local = vec![(usize::MAX, 0); n];
        for (g, states) in structure.groups.iter().enumerate() {
            for (r, &i) in states.iter().enumerate() {
                if i >= n || local[i].0 != usize::MAX {
                    return;
                }
                local[i] = (g, r);
            }
        }
        let consistent = structure.rows.len() == n
            && local.iter().all(|l| l.0 != usize::MAX)
            && structure
                .rows
                .iter()
                .enumerate()
                .all(|(j, rows)| rows.iter().all(|&i| i < n && local[i].0 == local[j].0));
        if !consistent {
            return;
        }
        self.groups = structure.groups.iter().cloned().map(Group::new).collect();
        self.colours = structure.colours();
        self.rows = structure.rows.clone();
        self.local = local;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::testing::*;
    use crate::solver::Dopri5;

    fn solver(n: usize, rtol: f64) -> Rosenbrock {
        Rosenbrock::new(n, tol(rtol, rtol, n))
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

    /// Error at t = 1 of x' = cos(t) x (x = exp(sin t)) with `steps` equal steps.
    fn fixed_step_error(steps: usize) -> f64 {
        let mut s = solver(1, 1.0);
        let mut sys = FnSys::new(1, |t, x, dx| dx[0] = t.cos() * x[0]);
        let mut x = [1.0];
        let h = 1.0 / steps as f64;
        for i in 0..steps {
            let t = i as f64 * h;
            s.step(&mut sys, t, &mut x, t + h).unwrap();
            s.h_next = Some(1.0);
        }
        (x[0] - 1f64.sin().exp()).abs()
    }

    #[test]
    fn observed_order_is_four() {
        // Checks the coefficients and the df/dt term: the problem is non-autonomous.
        let order = (fixed_step_error(16) / fixed_step_error(32)).log2();
        assert!((order - 4.0).abs() < 0.3, "order {order}");
    }

    /// x1' = -1e6 (x1 - cos t), x2' = x1 - x2, x(0) = (1, 0).
    fn stiff_exact(t: f64) -> [f64; 2] {
        let l = 1e6;
        let (a, b, c) = (
            l * l / (1.0 + l * l),
            l / (1.0 + l * l),
            1.0 / (1.0 + l * l),
        );
        let (s, co) = t.sin_cos();
        let e = (-l * t).exp();
        let x2p = |t: f64| {
            let (s, co) = t.sin_cos();
            a * (co + s) / 2.0 + b * (s - co) / 2.0 + c * (-l * t).exp() / (1.0 - l)
        };
        let d = -x2p(0.0);
        [a * co + b * s + c * e, x2p(t) + d * (-t).exp()]
    }

    fn stiff_run(s: &mut dyn Stepper, t_end: f64) -> (f64, usize) {
        let mut sys = FnSys::new(2, |t, x, dx| {
            dx[0] = -1e6 * (x[0] - t.cos());
            dx[1] = x[0] - x[1];
        });
        let mut x = [1.0, 0.0];
        let steps = run(s, &mut sys, &mut x, 0.0, t_end).unwrap();
        let e = stiff_exact(t_end);
        let err = (x[0] - e[0]).abs().max((x[1] - e[1]).abs());
        (err, steps)
    }

    #[test]
    fn stiff_system_is_cheap_and_accurate() {
        let (err, steps) = stiff_run(&mut solver(2, 1e-6), 1.0);
        assert!(err < 1e-5, "rodas4 error {err:e}");
        let (err_d, steps_d) = stiff_run(&mut Dopri5::new(2, tol(1e-6, 1e-6, 2)), 1.0);
        assert!(err_d < 1e-5, "dopri5 error {err_d:e}");
        assert!(
            steps * 50 <= steps_d,
            "rodas4 {steps} steps, dopri5 {steps_d}"
        );
    }

    #[test]
    fn robertson() {
        // Reference at t = 40 (Hairer & Wanner, II, IV.10).
        let reference = [0.715_827_068_7, 9.185_534_765e-6, 0.284_163_745_7];
        let mut t = tol(1e-7, 1e-8, 3);
        t.atol[1] = 1e-13;
        let mut s = Rosenbrock::new(3, t);
        let mut sys = FnSys::new(3, |_t, y, dy| {
            let (a, b) = (0.04 * y[0], 1e4 * y[1] * y[2]);
            let c = 3e7 * y[1] * y[1];
            dy[0] = -a + b;
            dy[1] = a - b - c;
            dy[2] = c;
        });
        let mut y = [1.0, 0.0, 0.0];
        let steps = run(&mut s, &mut sys, &mut y, 0.0, 40.0).unwrap();
        for (v, r) in y.iter().zip(reference) {
            assert!((v - r).abs() < 1e-5 * r, "{v} vs {r}");
        }
        assert!(steps < 200, "{steps} steps");
    }

    #[test]
    fn lands_on_t_stop_and_continues_after_reset() {
        check_t_stop_and_reset(&mut solver(1, 1e-8), 1e-7);
    }

    #[test]
    fn blow_up_is_step_too_small() {
        check_blow_up(&mut solver(2, 1e-6));
        check_nan_rejected(&mut solver(2, 1e-6));
    }

    #[test]
    fn reset_keeps_step_size() {
        let mut s = solver(1, 1e-6);
        let mut sys = FnSys::new(1, |_t, x, dx| dx[0] = -x[0]);
        run(&mut s, &mut sys, &mut [1.0], 0.0, 1.0).unwrap();
        let h = s.h_next.unwrap();
        s.reset();
        assert_eq!(s.h_next, Some(h));
    }
}
