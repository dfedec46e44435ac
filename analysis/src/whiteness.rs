//! Residual tests of system identification practice (Ljung, ch. 16): a correct model
//! leaves white residuals that are independent of past inputs. Normalised
//! autocorrelation against the 99 % bounds +-2.58/sqrt(N), the Ljung-Box portmanteau
//! statistic, and the input-residual cross-correlation test.

use crate::experiment::{first_varying_input, Experiment};
use crate::metrics::Comparison;
use serde::Serialize;

/// Two-sided 99 % normal quantile.
const Z99: f64 = 2.5758;
/// One-sided 99 % normal quantile (for the chi-square approximation).
const Z99_ONE_SIDED: f64 = 2.3263;

/// Upper 99 % quantile of the chi-square distribution with `dof` degrees of freedom
/// (Wilson-Hilferty approximation; within a few per cent for dof >= 3).
pub fn chi2_quantile_99(dof: usize) -> f64 {
    let m = dof.max(1) as f64;
    let a = 2.0 / (9.0 * m);
    m * (1.0 - a + Z99_ONE_SIDED * a.sqrt()).powi(3)
}

fn centred(x: &[f64]) -> Vec<f64> {
    let m = x.iter().sum::<f64>() / x.len().max(1) as f64;
    x.iter().map(|v| v - m).collect()
}

/// Normalised autocorrelation r(k) = sum e(t) e(t-k) / sum e(t)^2, k = 0..=max_lag,
/// of the mean-removed series. Empty when the series is shorter than two samples or
/// constant.
pub fn autocorrelation(e: &[f64], max_lag: usize) -> Vec<f64> {
    if e.len() < 2 {
        return Vec::new();
    }
    let e = centred(e);
    let r0: f64 = e.iter().map(|v| v * v).sum();
    if !r0.is_finite() || r0 <= 0.0 {
        return Vec::new();
    }
    (0..=max_lag.min(e.len() - 1))
        .map(|k| e[k..].iter().zip(&e).map(|(a, b)| a * b).sum::<f64>() / r0)
        .collect()
}

/// Normalised cross-correlation r(k) = sum u(t-k) e(t) / sqrt(sum u^2 sum e^2) for
/// k = -max_lag..=max_lag (index k + max_lag); positive k: input leads the residual.
/// Empty on short or constant series.
pub fn cross_correlation(u: &[f64], e: &[f64], max_lag: usize) -> Vec<f64> {
    let n = u.len().min(e.len());
    if n < 2 {
        return Vec::new();
    }
    let (u, e) = (centred(&u[..n]), centred(&e[..n]));
    let norm = (u.iter().map(|v| v * v).sum::<f64>() * e.iter().map(|v| v * v).sum::<f64>()).sqrt();
    if !norm.is_finite() || norm <= 0.0 {
        return Vec::new();
    }
    let m = max_lag.min(n - 1) as isize;
    (-m..=m)
        .map(|k| {
            let s: f64 = if k >= 0 {
                let k = k as usize;
                e[k..].iter().zip(&u).map(|(a, b)| a * b).sum()
            } else {
                let k = (-k) as usize;
                u[k..].iter().zip(&e).map(|(a, b)| a * b).sum()
            };
            s / norm
        })
        .collect()
}

/// The residual whiteness test.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Whiteness {
    /// Normalised autocorrelation, lags 0..=max_lag (`r[0] = 1`).
    pub acf: Vec<f64>,
    /// 99 % confidence bound 2.58/sqrt(N) for a white sequence.
    pub bound: f64,
    /// Fraction of lags 1..=max_lag outside the bound (about 0.01 for white residuals).
    pub fraction_outside: f64,
    /// Ljung-Box statistic Q = N (N+2) sum r(k)^2 / (N-k), k = 1..=max_lag.
    pub q: f64,
    /// Its 99 % chi-square threshold (max_lag degrees of freedom).
    pub q_threshold: f64,
    /// Q below the threshold: no evidence against whiteness.
    pub white: bool,
    pub n: usize,
}

/// Tests the residuals `e` for whiteness over lags 1..=max_lag (e.g. 25). None when
/// the series is too short (fewer than max_lag + 10 samples) or constant.
pub fn whiteness(e: &[f64], max_lag: usize) -> Option<Whiteness> {
    let n = e.len();
    if max_lag == 0 || n < max_lag + 10 {
        return None;
    }
    let acf = autocorrelation(e, max_lag);
    if acf.len() != max_lag + 1 {
        return None;
    }
    let nf = n as f64;
    let bound = Z99 / nf.sqrt();
    let outside = acf[1..].iter().filter(|r| r.abs() > bound).count();
    let q = nf
        * (nf + 2.0)
        * (1..=max_lag)
            .map(|k| acf[k] * acf[k] / (nf - k as f64))
            .sum::<f64>();
    let q_threshold = chi2_quantile_99(max_lag);
    Some(Whiteness {
        fraction_outside: outside as f64 / max_lag as f64,
        bound,
        q,
        q_threshold,
        white: q < q_threshold,
        acf,
        n,
    })
}

/// The input-residual independence test.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Independence {
    /// Cross-correlation for lags -max_lag..=max_lag (index k + max_lag).
    pub ccf: Vec<f64>,
    pub max_lag: usize,
    /// 99 % bound 2.58/sqrt(N) (exact when input or residual is white).
    pub bound: f64,
    /// Fraction of lags outside the bound.
    pub fraction_outside: f64,
    /// Largest |r(k)| and its lag (samples).
    pub peak: (f64, isize),
    /// S = N sum r(k)^2 over lags 0..=max_lag (input leading), chi-square(max_lag + 1)
    /// under independence when the input is white.
    pub s: f64,
    pub s_threshold: f64,
    /// S below the threshold and no more than 1 % of lags outside the bound.
    pub independent: bool,
    pub n: usize,
}

/// Tests whether the residuals `e` are independent of the input `u` (past inputs: lag
/// k >= 0). A correlation at positive lags means input dynamics the model misses. None
/// on short or constant series.
pub fn independence(u: &[f64], e: &[f64], max_lag: usize) -> Option<Independence> {
    let n = u.len().min(e.len());
    if max_lag == 0 || n < max_lag + 10 {
        return None;
    }
    let ccf = cross_correlation(u, e, max_lag);
    if ccf.len() != 2 * max_lag + 1 {
        return None;
    }
    let nf = n as f64;
    let bound = Z99 / nf.sqrt();
    let outside = ccf.iter().filter(|r| r.abs() > bound).count();
    let peak = ccf
        .iter()
        .enumerate()
        .fold((0.0, 0isize), |(m, l), (i, &r)| {
            if r.abs() > m {
                (r.abs(), i as isize - max_lag as isize)
            } else {
                (m, l)
            }
        });
    let s = nf * ccf[max_lag..].iter().map(|r| r * r).sum::<f64>();
    let s_threshold = chi2_quantile_99(max_lag + 1);
    let fraction_outside = outside as f64 / ccf.len() as f64;
    Some(Independence {
        independent: s < s_threshold && fraction_outside <= 0.05,
        ccf,
        max_lag,
        bound,
        fraction_outside,
        peak,
        s,
        s_threshold,
        n,
    })
}

/// How many lags the residual tests of a comparison look at.
pub const RESIDUAL_LAGS: usize = 25;

/// The residual tests of one experiment and channel of a comparison.
#[derive(Clone, Debug, Serialize)]
pub struct ResidualTests {
    pub experiment: String,
    pub channel: String,
    /// `None` when the record is too short.
    pub whiteness: Option<Whiteness>,
    /// Against the experiment's first varying input, by name; `None` without one.
    pub independence: Option<(String, Independence)>,
}

/// Whiteness of every residual of `cmp`, and its independence of the first varying
/// input (of `inports`) of its experiment, over [`RESIDUAL_LAGS`] lags.
pub fn residual_tests(
    cmp: &Comparison,
    exps: &[Experiment],
    inports: &[String],
) -> Vec<ResidualTests> {
    let mut out = Vec::new();
    for e in &cmp.experiments {
        let input = exps
            .iter()
            .find(|x| x.name == e.name)
            .and_then(|x| first_varying_input(x, inports));
        for (c, ch) in e.channels.iter().enumerate() {
            let r = e.residual(c);
            out.push(ResidualTests {
                experiment: e.name.clone(),
                channel: ch.channel.clone(),
                whiteness: whiteness(&r, RESIDUAL_LAGS),
                independence: input.and_then(|(name, u)| {
                    independence(u, &r, RESIDUAL_LAGS).map(|t| (name.to_string(), t))
                }),
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::freq::tests::gauss;

    #[test]
    fn chi2_quantile_is_close_to_tables() {
        // chi2_0.99(10) = 23.209, (25) = 44.314
        assert!((chi2_quantile_99(10) - 23.209).abs() < 0.1);
        assert!((chi2_quantile_99(25) - 44.314).abs() < 0.1);
    }

    #[test]
    fn white_noise_passes_and_coloured_noise_fails() {
        let e = gauss(4000, 7);
        let w = whiteness(&e, 25).unwrap();
        assert!(w.white, "Q {} threshold {}", w.q, w.q_threshold);
        assert!(w.fraction_outside <= 0.08);
        assert!((w.acf[0] - 1.0).abs() < 1e-12);
        // first-order coloured noise
        let mut c = e.clone();
        for k in 1..c.len() {
            c[k] += 0.6 * c[k - 1];
        }
        let w = whiteness(&c, 25).unwrap();
        assert!(!w.white && w.fraction_outside > 0.1, "{w:?}");
        assert!((w.acf[1] - 0.6).abs() < 0.05);
    }

    #[test]
    fn residual_correlated_with_past_input_fails_independence() {
        let u = gauss(3000, 11);
        let noise = gauss(3000, 12);
        let ok = independence(&u, &noise, 20).unwrap();
        assert!(ok.independent, "{ok:?}");
        // residual carries a delayed input: a missed dynamic
        let e: Vec<f64> = (0..3000)
            .map(|k| noise[k] + if k >= 3 { 0.3 * u[k - 3] } else { 0.0 })
            .collect();
        let bad = independence(&u, &e, 20).unwrap();
        assert!(!bad.independent);
        assert_eq!(bad.peak.1, 3);
    }

    #[test]
    fn degenerate_series() {
        assert!(whiteness(&[], 10).is_none());
        assert!(whiteness(&[1.0; 100], 10).is_none());
        assert!(whiteness(&[1.0, 2.0, 3.0], 10).is_none());
        assert!(independence(&[1.0; 50], &gauss(50, 1), 5).is_none());
        assert!(autocorrelation(&[1.0], 3).is_empty());
    }
}
