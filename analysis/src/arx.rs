//! Black-box input-output models (Ljung; used on Brito's bench, docs/sources.md): ARX
//! by linear least squares and ARMAX by extended least squares (the pseudo-linear
//! regression that adds past residuals to the regressor), with one-step and simulation
//! prediction and the fit % used to validate on a separate record.
//!
//! Ljung's convention: A(q) y(k) = B(q) u(k) + C(q) e(k), with
//! A = 1 + a1 q^-1 + ... + a_na q^-na, B = q^-nk (b1 + b2 q^-1 + ... + b_nb q^-(nb-1)),
//! C = 1 + c1 q^-1 + ... + c_nc q^-nc. The paper's y(k) = alpha1 y(k-1) + ... has
//! alpha_i = -a_i.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use servoscope_engine::error::{Error, Result};

/// Which estimator produced a model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum ArxMethod {
    /// Ordinary least squares on the ARX regressor.
    LeastSquares,
    /// Extended least squares (ARMAX noise model).
    ExtendedLeastSquares,
}

/// An identified ARX (or ARMAX) model.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Arx {
    /// a1..a_na of A(q).
    pub a: Vec<f64>,
    /// b1..b_nb of B(q).
    pub b: Vec<f64>,
    /// c1..c_nc of C(q) (empty for ARX).
    pub c: Vec<f64>,
    /// Input delay in samples (>= 0).
    pub nk: usize,
    /// Variance of the estimation residuals.
    pub noise_variance: f64,
    /// Number of regression rows used.
    pub n: usize,
    pub method: ArxMethod,
    /// ELS iterations run (0 for LS).
    pub iterations: usize,
}

/// Fit % = 100 (1 - ||y - yhat|| / ||y - mean y||): 100 is perfect, 0 is no better than
/// the mean, negative is worse. NaN when y is constant or the lengths give no sample.
pub fn fit_percent(y: &[f64], yhat: &[f64]) -> f64 {
    let n = y.len().min(yhat.len());
    if n == 0 {
        return f64::NAN;
    }
    let m = y[..n].iter().sum::<f64>() / n as f64;
    let num: f64 = y[..n]
        .iter()
        .zip(yhat)
        .map(|(a, b)| (a - b) * (a - b))
        .sum();
    let den: f64 = y[..n].iter().map(|a| (a - m) * (a - m)).sum();
    if den <= 0.0 {
        return f64::NAN;
    }
    100.0 * (1.0 - (num / den).sqrt())
}

/// Least squares by SVD on column-scaled regressors (rank-deficient columns get zero).
fn solve_ls(phi: &DMatrix<f64>, y: &DVector<f64>) -> Result<DVector<f64>> {
    let p = phi.ncols();
    let scale: Vec<f64> = (0..p)
        .map(|j| {
            let s = phi.column(j).norm();
            if s > 0.0 {
                s
            } else {
                1.0
            }
        })
        .collect();
    let mut ps = phi.clone();
    for (j, &sj) in scale.iter().enumerate() {
        ps.column_mut(j).unscale_mut(sj);
    }
    let svd = ps.svd(true, true);
    let smax = svd.singular_values.max();
    if !(smax.is_finite()) || smax == 0.0 {
        return Err(Error::Data(
            "ARX: the regressors are all zero or not finite".into(),
        ));
    }
    let th = svd
        .solve(y, 1e-12 * smax)
        .map_err(|e| Error::Data(format!("ARX: least squares failed: {e}")))?;
    Ok(DVector::from_iterator(
        p,
        th.iter().zip(&scale).map(|(t, s)| t / s),
    ))
}

/// First row with a full regressor.
fn first_row(na: usize, nb: usize, nc: usize, nk: usize) -> usize {
    na.max(if nb > 0 { nk + nb - 1 } else { 0 }).max(nc).max(1)
}

/// Regressor row k: [-y(k-1) .. -y(k-na), u(k-nk) .. u(k-nk-nb+1), e(k-1) .. e(k-nc)].
/// Orders (na, nb, nc, nk).
type Orders = (usize, usize, usize, usize);

fn regressor(y: &[f64], u: &[f64], e: &[f64], k: usize, o: Orders, row: &mut [f64]) {
    let (na, nb, nc, nk) = o;
    for i in 0..na {
        row[i] = -y[k - 1 - i];
    }
    for i in 0..nb {
        row[na + i] = u[k - nk - i];
    }
    for i in 0..nc {
        row[na + nb + i] = e[k - 1 - i];
    }
}

fn check(y: &[f64], u: &[f64], na: usize, nb: usize, nc: usize, nk: usize) -> Result<usize> {
    if y.len() != u.len() {
        return Err(Error::Usage(format!(
            "ARX: y has {} samples and u {}",
            y.len(),
            u.len()
        )));
    }
    if na + nb + nc == 0 {
        return Err(Error::Usage(
            "ARX: no parameter to estimate (na = nb = nc = 0)".into(),
        ));
    }
    if y.iter().chain(u).any(|v| !v.is_finite()) {
        return Err(Error::Data("ARX: the data holds non-finite values".into()));
    }
    let k0 = first_row(na, nb, nc, nk);
    let p = na + nb + nc;
    if y.len() < k0 + p + 1 {
        return Err(Error::Data(format!(
            "ARX: {} samples are too few for {p} parameters",
            y.len()
        )));
    }
    Ok(k0)
}

fn estimate(y: &[f64], u: &[f64], e: &[f64], o: Orders, k0: usize) -> Result<DVector<f64>> {
    let (na, nb, nc, nk) = o;
    let p = na + nb + nc;
    let rows = y.len() - k0;
    let mut phi = DMatrix::zeros(rows, p);
    let mut row = vec![0.0; p];
    for k in k0..y.len() {
        regressor(y, u, e, k, (na, nb, nc, nk), &mut row);
        for j in 0..p {
            phi[(k - k0, j)] = row[j];
        }
    }
    solve_ls(&phi, &DVector::from_column_slice(&y[k0..]))
}

/// ARX(na, nb, nk) by least squares on output `y` and input `u` (same length).
pub fn arx(y: &[f64], u: &[f64], na: usize, nb: usize, nk: usize) -> Result<Arx> {
    let k0 = check(y, u, na, nb, 0, nk)?;
    let th = estimate(y, u, &[], (na, nb, 0, nk), k0)?;
    let mut m = Arx {
        a: th.as_slice()[..na].to_vec(),
        b: th.as_slice()[na..na + nb].to_vec(),
        c: Vec::new(),
        nk,
        noise_variance: 0.0,
        n: y.len() - k0,
        method: ArxMethod::LeastSquares,
        iterations: 0,
    };
    let e = m.residuals(y, u);
    m.noise_variance = e[k0..].iter().map(|v| v * v).sum::<f64>() / (y.len() - k0) as f64;
    Ok(m)
}

/// ARMAX(na, nb, nc, nk) by extended least squares: starts from the ARX estimate and
/// re-estimates with the past residuals in the regressor until the parameters settle
/// (relative change below 1e-8) or `max_iter` passes.
pub fn els(
    y: &[f64],
    u: &[f64],
    na: usize,
    nb: usize,
    nc: usize,
    nk: usize,
    max_iter: usize,
) -> Result<Arx> {
    let k0 = check(y, u, na, nb, nc, nk)?;
    let start = arx(y, u, na, nb, nk)?;
    if nc == 0 {
        return Ok(start);
    }
    let mut m = Arx {
        c: vec![0.0; nc],
        method: ArxMethod::ExtendedLeastSquares,
        n: y.len() - k0,
        ..start
    };
    let mut e = m.residuals(y, u);
    for it in 1..=max_iter.max(1) {
        let th = estimate(y, u, &e, (na, nb, nc, nk), k0)?;
        let old: Vec<f64> = m.a.iter().chain(&m.b).chain(&m.c).copied().collect();
        m.a = th.as_slice()[..na].to_vec();
        m.b = th.as_slice()[na..na + nb].to_vec();
        m.c = th.as_slice()[na + nb..].to_vec();
        m.iterations = it;
        // an unstable C would make the residual filter 1/C diverge: shrink it
        if !m.c_is_stable() {
            m.c.iter_mut()
                .enumerate()
                .for_each(|(i, c)| *c *= 0.95f64.powi(i as i32 + 1));
        }
        e = m.residuals(y, u);
        let change = th
            .iter()
            .zip(&old)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let size = th.iter().map(|v| v.abs()).fold(1e-300, f64::max);
        if change < 1e-8 * size {
            break;
        }
    }
    m.noise_variance = e[k0..].iter().map(|v| v * v).sum::<f64>() / (y.len() - k0) as f64;
    Ok(m)
}

impl Arx {
    /// (na, nb, nc, nk).
    pub fn orders(&self) -> (usize, usize, usize, usize) {
        (self.a.len(), self.b.len(), self.c.len(), self.nk)
    }

    fn k0(&self) -> usize {
        let (na, nb, nc, nk) = self.orders();
        first_row(na, nb, nc, nk)
    }

    /// Whether the residual filter 1/C(q) is stable (exact for nc <= 2, a sufficient
    /// condition beyond); keeps ELS iterations bounded.
    fn c_is_stable(&self) -> bool {
        self.c.iter().map(|c| c.abs()).sum::<f64>() < 1.0
            || match self.c.len() {
                1 => self.c[0].abs() < 1.0,
                2 => {
                    let (c1, c2) = (self.c[0], self.c[1]);
                    c2.abs() < 1.0 && c1.abs() < 1.0 + c2
                }
                _ => false,
            }
    }

    /// One-step-ahead prediction yhat(k|k-1) from measured outputs and inputs (the
    /// first samples, before a full regressor exists, are the measured values).
    pub fn predict(&self, y: &[f64], u: &[f64]) -> Vec<f64> {
        let n = y.len().min(u.len());
        let (na, nb, nc, nk) = self.orders();
        let k0 = self.k0();
        let mut yhat = y[..n].to_vec();
        let mut e = vec![0.0; n];
        let mut row = vec![0.0; na + nb + nc];
        for k in k0.min(n)..n {
            regressor(y, u, &e, k, (na, nb, nc, nk), &mut row);
            yhat[k] = row
                .iter()
                .zip(self.a.iter().chain(&self.b).chain(&self.c))
                .map(|(r, t)| r * t)
                .sum();
            e[k] = y[k] - yhat[k];
        }
        yhat
    }

    /// Residuals y - yhat(k|k-1) (zero before a full regressor exists).
    pub fn residuals(&self, y: &[f64], u: &[f64]) -> Vec<f64> {
        self.predict(y, u)
            .iter()
            .zip(y)
            .map(|(p, y)| y - p)
            .collect()
    }

    /// Simulation (free-run) prediction from the input alone; `y_init` gives the first
    /// outputs (missing ones are zero), the noise model is ignored.
    pub fn simulate(&self, u: &[f64], y_init: &[f64]) -> Vec<f64> {
        let n = u.len();
        let (na, nb, _, nk) = self.orders();
        let mut y = vec![0.0; n];
        for k in 0..n {
            if k < y_init.len() && k < self.k0() {
                y[k] = y_init[k];
                continue;
            }
            let mut v = 0.0;
            for i in 0..na {
                if k > i {
                    v -= self.a[i] * y[k - 1 - i];
                }
            }
            for i in 0..nb {
                if k >= nk + i {
                    v += self.b[i] * u[k - nk - i];
                }
            }
            y[k] = v;
        }
        y
    }

    /// Static gain B(1)/A(1) (infinite for an integrating model).
    pub fn static_gain(&self) -> f64 {
        self.b.iter().sum::<f64>() / (1.0 + self.a.iter().sum::<f64>())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::freq::tests::gauss;

    const A: [f64; 2] = [-1.5, 0.7];
    const B: [f64; 2] = [1.0, 0.5];

    /// y(k) = 1.5 y(k-1) - 0.7 y(k-2) + u(k-1) + 0.5 u(k-2) + C(q) e(k)
    fn generate(n: usize, seed: u64, sigma: f64, c1: f64) -> (Vec<f64>, Vec<f64>) {
        let u: Vec<f64> = gauss(n, seed).iter().map(|v| v.signum()).collect(); // PRBS-like
        let e: Vec<f64> = gauss(n, seed + 100).iter().map(|v| sigma * v).collect();
        let mut y = vec![0.0; n];
        for k in 2..n {
            y[k] = -A[0] * y[k - 1] - A[1] * y[k - 2]
                + B[0] * u[k - 1]
                + B[1] * u[k - 2]
                + e[k]
                + c1 * e[k - 1];
        }
        (y, u)
    }

    #[test]
    fn least_squares_recovers_a_known_arx_system_and_validates() {
        let (y, u) = generate(4000, 1, 0.1, 0.0);
        let m = arx(&y, &u, 2, 2, 1).unwrap();
        for (est, tru) in m.a.iter().chain(&m.b).zip(A.iter().chain(&B)) {
            assert!((est - tru).abs() < 0.01, "{:?} {:?}", m.a, m.b);
        }
        assert!((m.noise_variance - 0.01).abs() < 0.002);
        assert_eq!(m.method, ArxMethod::LeastSquares);
        // validate on another record: simulation fit high, one-step higher still
        let (yv, uv) = generate(2000, 2, 0.1, 0.0);
        let sim = fit_percent(&yv, &m.simulate(&uv, &[]));
        let one = fit_percent(&yv, &m.predict(&yv, &uv));
        assert!(sim > 90.0 && one > sim, "sim {sim} one-step {one}");
        assert!((m.static_gain() - 1.5 / 0.2).abs() < 0.3);
    }

    #[test]
    fn extended_least_squares_removes_the_bias_of_coloured_noise() {
        let (y, u) = generate(6000, 3, 0.5, 0.8);
        let ls = arx(&y, &u, 2, 2, 1).unwrap();
        let el = els(&y, &u, 2, 2, 1, 1, 50).unwrap();
        let err = |m: &Arx| {
            m.a.iter()
                .chain(&m.b)
                .zip(A.iter().chain(&B))
                .map(|(e, t)| (e - t).abs())
                .fold(0.0, f64::max)
        };
        assert!(err(&el) < 0.03, "ELS {:?} {:?} {:?}", el.a, el.b, el.c);
        assert!(
            err(&ls) > 2.0 * err(&el),
            "LS {} ELS {}",
            err(&ls),
            err(&el)
        );
        assert!((el.c[0] - 0.8).abs() < 0.05, "{:?}", el.c);
        assert_eq!(el.method, ArxMethod::ExtendedLeastSquares);
        assert!(el.iterations > 1);
    }

    #[test]
    fn degenerate_data_gives_errors_not_panics() {
        assert!(arx(&[], &[], 2, 2, 1).is_err());
        assert!(arx(&[1.0; 5], &[1.0; 5], 2, 2, 1).is_err());
        assert!(arx(&[0.0; 100], &[0.0; 100], 2, 2, 1).is_err());
        assert!(arx(&[1.0; 10], &[1.0; 9], 1, 1, 1).is_err());
        assert!(arx(&[1.0; 10], &[1.0; 10], 0, 0, 1).is_err());
        // a constant input makes the regressor rank deficient: still an answer
        let y: Vec<f64> = (0..50).map(|k| 1.0 - 0.5f64.powi(k)).collect();
        assert!(arx(&y, &[1.0; 50], 1, 1, 1).is_ok());
        assert!(fit_percent(&[1.0, 1.0], &[1.0, 2.0]).is_nan());
        assert!((fit_percent(&[1.0, 2.0, 3.0], &[1.0, 2.0, 3.0]) - 100.0).abs() < 1e-12);
    }
}
