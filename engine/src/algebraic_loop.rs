//! Algebraic loops: the outputs of the torn blocks are unknowns, solved at each
//! evaluation by damped Newton on scaled unknowns with a finite-difference Jacobian.

use crate::error::SimError;
use crate::evaluator::Evaluator;
use crate::solver::dense::{lu_factor, lu_solve};

pub(crate) struct AlgebraicLoop {
    /// Blocks evaluated from the guesses, in order.
    pub order: Vec<usize>,
    /// Blocks whose outputs are the unknowns (constraint blocks included).
    pub torn: Vec<usize>,
    /// Per torn block: a constraint block (residual = its inputs) or a torn ordinary
    /// block (residual = its recomputed outputs minus the guess).
    pub constraint: Vec<bool>,
    /// Signal slots of the unknowns and their typical sizes.
    pub unknowns: Vec<usize>,
    pub scale: Vec<f64>,
    /// Residual scales (constraint inputs are scaled by their own quantity).
    pub residual_scale: Vec<f64>,
    pub names: String,
    pub work: Newton,
}

/// Newton's buffers, kept between evaluations (solving allocates nothing).
#[derive(Default)]
pub(crate) struct Newton {
    z: Vec<f64>,
    r: Vec<f64>,
    r_trial: Vec<f64>,
    dz: Vec<f64>,
    jac: Vec<f64>,
    piv: Vec<usize>,
}

fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, &a| {
        if a.is_nan() {
            f64::INFINITY
        } else {
            m.max(a.abs())
        }
    })
}

impl Newton {
    /// Buffers for `n` unknowns.
    pub fn new(n: usize) -> Self {
        Newton {
            z: vec![0.0; n],
            r: vec![0.0; n],
            r_trial: vec![0.0; n],
            dz: vec![0.0; n],
            jac: vec![0.0; n * n],
            piv: vec![0; n],
        }
    }
}

impl AlgebraicLoop {
    /// The residual for the scaled guess `z`, into `out`; the signals then hold the
    /// loop's outputs for that guess.
    fn residual(&self, z: &[f64], out: &mut [f64], t: f64, x: &[f64], ev: &mut Evaluator) {
        for (k, &slot) in self.unknowns.iter().enumerate() {
            ev.signals[slot] = z[k] * self.scale[k];
        }
        for &b in &self.order {
            ev.outputs(b, t, x);
        }
        let mut k = 0;
        for (&b, &constraint) in self.torn.iter().zip(&self.constraint) {
            let (y, guess) = ev.trial(b, t, x, constraint);
            for j in 0..y.len() {
                let r = if constraint { y[j] } else { y[j] - guess[j] };
                out[k + j] = r / self.residual_scale[k + j];
            }
            k += y.len();
        }
    }

    /// Solves the loop at (t, x), starting from the unknowns' current values.
    pub fn solve(&mut self, t: f64, x: &[f64], ev: &mut Evaluator) -> Result<(), SimError> {
        const TOL: f64 = 1e-10;
        let Newton {
            mut z,
            mut r,
            r_trial: mut rt,
            mut dz,
            mut jac,
            mut piv,
        } = std::mem::take(&mut self.work);
        let n = self.unknowns.len();
        for ((zk, &slot), &scale) in z.iter_mut().zip(&self.unknowns).zip(&self.scale) {
            *zk = ev.signals[slot] / scale;
        }
        self.residual(&z, &mut r, t, x, ev);
        let mut norm = norm_inf(&r);
        let mut ok = norm < TOL;
        for _ in 0..60 {
            if ok {
                break;
            }
            for j in 0..n {
                let h = 1e-7 * z[j].abs().max(1e-3);
                let zj = z[j];
                z[j] = zj + h;
                self.residual(&z, &mut rt, t, x, ev);
                z[j] = zj;
                for i in 0..n {
                    jac[i * n + j] = (rt[i] - r[i]) / h;
                }
            }
            if lu_factor(&mut jac, n, &mut piv).is_err() {
                break;
            }
            for i in 0..n {
                dz[i] = -r[i];
            }
            lu_solve(&jac, n, &piv, &mut dz);
            let mut lambda = 1.0;
            loop {
                for i in 0..n {
                    rt[i] = z[i] + lambda * dz[i];
                }
                std::mem::swap(&mut rt, &mut z);
                self.residual(&z, &mut rt, t, x, ev);
                let trial = norm_inf(&rt);
                if trial < (1.0 - 1e-4 * lambda) * norm || lambda < 1e-3 {
                    std::mem::swap(&mut rt, &mut r);
                    norm = trial;
                    break;
                }
                // undo: z holds the trial point, rt its residual; recover z from the step
                for i in 0..n {
                    z[i] -= lambda * dz[i];
                }
                lambda *= 0.5;
            }
            ok = norm < TOL;
        }
        // leave the signals consistent with the final unknowns
        self.residual(&z, &mut rt, t, x, ev);
        self.work = Newton {
            z,
            r,
            r_trial: rt,
            dz,
            jac,
            piv,
        };
        if !ok {
            return Err(SimError::LoopFailed {
                t,
                blocks: self.names.clone(),
                residual: norm,
            });
        }
        Ok(())
    }
}
