//! Fixed-step explicit Runge-Kutta methods: Euler, Heun, classic RK4 and Bogacki-Shampine 3.

use super::control::{add_comb, lin_comb};
use super::{OdeSystem, Stepper};
use crate::error::SimError;

/// An explicit Butcher tableau. `a[i]` holds the `i` coefficients of stage `i` on the
/// earlier stages (strictly lower triangular, so `a[0]` is empty).
#[derive(Clone, Debug, PartialEq)]
pub struct Tableau {
    /// Name reported by [`Stepper::name`].
    pub name: &'static str,
    /// Stage coefficients, row `i` of length `i`.
    pub a: Vec<Vec<f64>>,
    /// Weights of the stages in the solution.
    pub b: Vec<f64>,
    /// Stage times as fractions of the step.
    pub c: Vec<f64>,
}

impl Tableau {
    /// Forward Euler, order 1.
    pub fn euler() -> Self {
        Tableau {
            name: "euler",
            a: vec![vec![]],
            b: vec![1.0],
            c: vec![0.0],
        }
    }

    /// Heun's method (explicit trapezoid), order 2.
    pub fn heun() -> Self {
        Tableau {
            name: "heun",
            a: vec![vec![], vec![1.0]],
            b: vec![0.5, 0.5],
            c: vec![0.0, 1.0],
        }
    }

    /// The classic fourth-order Runge-Kutta method.
    pub fn rk4() -> Self {
        Tableau {
            name: "rk4",
            a: vec![vec![], vec![0.5], vec![0.0, 0.5], vec![0.0, 0.0, 1.0]],
            b: vec![1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
            c: vec![0.0, 0.5, 0.5, 1.0],
        }
    }

    /// Bogacki-Shampine, order 3. At a fixed step the fourth (FSAL, error) stage of the
    /// 3(2) pair is not needed, so three stages remain.
    pub fn bs3() -> Self {
        Tableau {
            name: "bs3",
            a: vec![vec![], vec![0.5], vec![0.0, 0.75]],
            b: vec![2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0],
            c: vec![0.0, 0.5, 0.75],
        }
    }

    /// Number of stages.
    pub fn stages(&self) -> usize {
        self.b.len()
    }

    /// R(z) = 1 + z bᵀ(I - zA)⁻¹𝟙 = 1 + Σ_k z^k bᵀA^(k-1)𝟙: a polynomial of degree s,
    /// A being strictly lower triangular.
    pub fn stability_polynomial(&self) -> Vec<f64> {
        let s = self.stages();
        let mut coeffs = vec![1.0];
        let mut v = vec![1.0; s]; // A^(k-1) 𝟙
        for _ in 0..s {
            coeffs.push(self.b.iter().zip(&v).map(|(b, v)| b * v).sum());
            v = self
                .a
                .iter()
                .map(|row| row.iter().zip(&v).map(|(a, v)| a * v).sum())
                .collect();
        }
        coeffs
    }
}

/// A fixed-step explicit Runge-Kutta solver.
pub struct Explicit {
    tableau: Tableau,
    h: f64,
    /// Stage derivatives, one buffer per stage.
    k: Vec<Vec<f64>>,
    /// Stage state.
    xs: Vec<f64>,
}

impl Explicit {
    /// A solver for `n` states stepping by `h` (> 0). Panics on an ill-formed tableau or
    /// a step that is not positive.
    pub fn new(tableau: Tableau, n: usize, h: f64) -> Self {
        let s = tableau.stages();
        assert!(h > 0.0, "fixed step must be positive, got {h}");
        assert!(s > 0 && tableau.c.len() == s && tableau.a.len() == s);
        assert!(tableau.a.iter().enumerate().all(|(i, row)| row.len() == i));
        Explicit {
            tableau,
            h,
            k: vec![vec![0.0; n]; s],
            xs: vec![0.0; n],
        }
    }
}

impl Stepper for Explicit {
    fn name(&self) -> &'static str {
        self.tableau.name
    }

    /// Nothing to forget: each step is independent of the previous ones.
    fn reset(&mut self) {}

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
        let (h, t_new) = if t_stop - t < self.h * (1.0 + 1e-9) {
            (t_stop - t, t_stop)
        } else {
            (self.h, t + self.h)
        };
        let tab = &self.tableau;
        for i in 0..tab.stages() {
            let (done, rest) = self.k.split_at_mut(i);
            if i == 0 {
                sys.rhs(t, x, &mut rest[0])?;
            } else {
                lin_comb(&mut self.xs, x, h, &tab.a[i], done);
                sys.rhs(t + tab.c[i] * h, &self.xs, &mut rest[0])?;
            }
        }
        add_comb(x, h, &tab.b, &self.k);
        Ok(t_new)
    }

    fn adaptive(&self) -> bool {
        false
    }

    fn stability_polynomial(&self) -> Option<Vec<f64>> {
        Some(self.tableau.stability_polynomial())
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn stability_polynomials_are_the_truncated_exponential() {
        // An explicit method of s = p stages and order p has R(z) = Σ_{k≤p} z^k/k!.
        for (tab, p) in [
            (Tableau::euler(), 1),
            (Tableau::heun(), 2),
            (Tableau::bs3(), 3),
            (Tableau::rk4(), 4),
        ] {
            let want: Vec<f64> = (0..=p)
                .scan(1.0, |f, k| {
                    *f /= if k == 0 { 1.0 } else { k as f64 };
                    Some(*f)
                })
                .collect();
            let got = tab.stability_polynomial();
            assert_eq!(got.len(), want.len(), "{}", tab.name);
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() < 1e-15, "{}: {got:?}", tab.name);
            }
        }
    }

    use super::*;
    use crate::solver::testing::*;

    fn solver(tab: Tableau, n: usize, h: f64) -> Explicit {
        Explicit::new(tab, n, h)
    }

    #[test]
    fn first_order_lag() {
        // (tableau, max error with h = 1 ms, tau = 0.1 s)
        for (tab, bound) in [
            (Tableau::euler(), 2e-3),
            (Tableau::heun(), 1e-5),
            (Tableau::bs3(), 1e-7),
            (Tableau::rk4(), 1e-10),
        ] {
            let name = tab.name;
            let err = lag_error(&mut solver(tab, 1, 1e-3));
            assert!(err < bound, "{name}: error {err:e}");
        }
    }

    #[test]
    fn oscillators_rk4_and_bs3() {
        let mut s = solver(Tableau::rk4(), 2, 1e-3);
        let e = undamped_error(&mut s);
        assert!(e < 1e-8, "rk4 undamped {e:e}");
        let e = damped_error(&mut s);
        assert!(e < 1e-8, "rk4 damped {e:e}");
        let mut s = solver(Tableau::bs3(), 2, 1e-3);
        let e = undamped_error(&mut s);
        assert!(e < 1e-5, "bs3 undamped {e:e}");
        let e = damped_error(&mut s);
        assert!(e < 1e-5, "bs3 damped {e:e}");
    }

    #[test]
    fn ramp_integrator_is_exact() {
        for tab in [Tableau::heun(), Tableau::bs3(), Tableau::rk4()] {
            let name = tab.name;
            let mut s = solver(tab, 1, 0.1);
            let mut sys = FnSys::new(1, |t, _x, dx| dx[0] = t);
            let mut x = [0.0];
            run(&mut s, &mut sys, &mut x, 0.0, 3.0).unwrap();
            assert!((x[0] - 4.5).abs() < 1e-12, "{name}: {}", x[0]);
        }
    }

    #[test]
    fn observed_orders() {
        // x' = cos(t) x, x(0) = 1: x = exp(sin t). Non-autonomous, so stage times matter.
        let err = |tab: Tableau, h: f64| {
            let mut s = solver(tab, 1, h);
            let mut sys = FnSys::new(1, |t, x, dx| dx[0] = t.cos() * x[0]);
            let mut x = [1.0];
            run(&mut s, &mut sys, &mut x, 0.0, 2.0).unwrap();
            (x[0] - 2f64.sin().exp()).abs()
        };
        for (tab, order) in [
            (Tableau::euler(), 1.0),
            (Tableau::heun(), 2.0),
            (Tableau::bs3(), 3.0),
            (Tableau::rk4(), 4.0),
        ] {
            let name = tab.name;
            let h = 1.0 / 32.0;
            let observed = (err(tab.clone(), h) / err(tab, h / 2.0)).log2();
            assert!((observed - order).abs() < 0.3, "{name}: order {observed}");
        }
    }

    #[test]
    fn lands_on_t_stop_and_continues_after_reset() {
        check_t_stop_and_reset(&mut solver(Tableau::rk4(), 1, 0.03), 1e-8);
    }

    #[test]
    fn no_sliver_step_before_t_stop() {
        let mut s = solver(Tableau::euler(), 1, 0.1);
        let mut sys = FnSys::new(1, |_t, _x, dx| dx[0] = 1.0);
        let mut x = [0.0];
        // Ten additions of 0.1 give 0.9999999999999999: without the rule an 11th step
        // of 1e-16 would follow.
        let steps = run(&mut s, &mut sys, &mut x, 0.0, 1.0).unwrap();
        assert_eq!(steps, 10);
    }

    #[test]
    fn names() {
        assert_eq!(solver(Tableau::bs3(), 1, 0.1).name(), "bs3");
        assert!(!solver(Tableau::rk4(), 1, 0.1).adaptive());
    }
}
