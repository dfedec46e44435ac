//! Model against measurement: per experiment and channel the NRMSE (RMS error over the
//! measured channel's range), max error, correlation, the channel's noise level estimated
//! from the data, and the noise-weighted chi-square that fits are judged by.

use crate::experiment::{run_experiment, Experiment};
use rayon::prelude::*;
use serde::Serialize;
use servoscope_engine::diagram::Simulation;
use servoscope_engine::error::Result;
use servoscope_engine::expr::Scope;
use servoscope_engine::registry::Registry;
use servoscope_engine::trace::Trace;
use servoscope_engine::units::Quantity;
use servoscope_engine::Model;
use std::collections::HashMap;

/// How one simulated channel matches its measurement.
#[derive(Clone, Debug, Serialize)]
pub struct ChannelFit {
    pub channel: String,
    pub quantity: Quantity,
    /// RMS error / (max - min) of the measured channel.
    pub nrmse: f64,
    pub rms: f64,
    pub max_error: f64,
    pub correlation: f64,
    /// Noise standard deviation of the channel's sensor, estimated from the measurements.
    pub noise: f64,
    /// Sum of squared residuals over noise variance.
    pub chi2: f64,
    pub n: usize,
}

/// One experiment: the channel figures and the series behind them.
#[derive(Clone, Debug, Serialize)]
pub struct ExperimentFit {
    pub name: String,
    pub channels: Vec<ChannelFit>,
    #[serde(skip)]
    pub time: Vec<f64>,
    #[serde(skip)]
    pub measured: Vec<Vec<f64>>,
    #[serde(skip)]
    pub simulated: Vec<Vec<f64>>,
}

impl ExperimentFit {
    /// Mean NRMSE over the channels.
    pub fn error(&self) -> f64 {
        mean(self.channels.iter().map(|c| c.nrmse))
    }
    /// Residual (simulated - measured) of channel `c`.
    pub fn residual(&self, c: usize) -> Vec<f64> {
        self.simulated[c]
            .iter()
            .zip(&self.measured[c])
            .map(|(s, m)| s - m)
            .collect()
    }
}

/// All experiments of a comparison.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    pub experiments: Vec<ExperimentFit>,
    /// Mean NRMSE over experiments and channels.
    pub error: f64,
    pub chi2: f64,
    pub n: usize,
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        s / n as f64
    }
}

/// Robust noise level of a sampled signal: the median absolute fourth difference (white
/// noise gives var(d4) = 70 sigma^2), floored by the data's resolution. The fourth
/// difference passes a 50 Hz oscillation sampled at 1 kHz at 1 % of its amplitude, so
/// hydraulic ringing well below the sample rate barely raises the estimate (the second
/// difference passed 10 % and read ringing pressures as 2.7 times their sensor's noise).
pub fn noise_level(y: &[f64]) -> f64 {
    if y.len() < 7 {
        return 0.0;
    }
    let mut d4: Vec<f64> = y
        .windows(5)
        .map(|w| (w[4] - 4.0 * w[3] + 6.0 * w[2] - 4.0 * w[1] + w[0]).abs())
        .collect();
    let mid = d4.len() / 2;
    d4.select_nth_unstable_by(mid, f64::total_cmp);
    let sigma = 1.4826 * d4[mid] / 70f64.sqrt();
    // Quantised data (encoders, ADCs) has a resolution: the smallest non-zero step.
    let step = y
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|d| *d > 0.0)
        .fold(f64::INFINITY, f64::min);
    let range = y.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - y.iter().cloned().fold(f64::INFINITY, f64::min);
    let resolution = if step.is_finite() {
        step / 12f64.sqrt()
    } else {
        0.0
    };
    sigma
        .max(resolution)
        .max(1e-9 * range.abs())
        .max(f64::MIN_POSITIVE)
}

/// Relative standard error of [`noise_level`] times sqrt(n), on `n` samples of white
/// noise (the median of correlated absolute fourth differences; measured on Gaussian
/// noise).
pub const NOISE_LEVEL_SPREAD: f64 = 1.6;

/// Noise level of every measured channel of every experiment, estimated once.
pub type NoiseMap = HashMap<(String, String), f64>;

/// One channel's sensor noise, estimated from every experiment that measures it.
#[derive(Clone, Debug, Serialize)]
pub struct ChannelNoise {
    pub channel: String,
    /// Standard deviation (SI).
    pub sigma: f64,
    /// Relative standard error of `sigma`.
    pub relative_error: f64,
    /// The experiments whose estimates were pooled.
    pub pooled: Vec<String>,
}

/// The noise of a channel is its sensor's, shared by every experiment of a suite, and a
/// signal's own roughness at the sample rate (stick-slip, ripple, fast sweeps) can only
/// raise an estimate. So each channel pools (weighted by length) the experiments whose
/// estimates agree with the lowest within their spread; the rest are rougher than their
/// sensor. Pooling rather than taking the lowest keeps the estimate unbiased: the lowest
/// of six noisy estimates runs 3 % low and puts a correct model at chi2/N 1.06.
/// Experiments where the channel never changes, or too short to estimate, are left out.
pub fn channel_noise(exps: &[Experiment], channel: &str) -> Option<ChannelNoise> {
    let estimates: Vec<(&str, f64, f64)> = exps
        .iter()
        .filter_map(|e| {
            let col = e.table.column(channel)?;
            let sigma = noise_level(col);
            let moving = col.iter().any(|v| *v != col[0]);
            let n = col.len().saturating_sub(4) as f64;
            (moving && sigma > 0.0 && n > 0.0)
                .then(|| (e.name.as_str(), sigma, NOISE_LEVEL_SPREAD / n.sqrt()))
        })
        .collect();
    let (_, lowest, lowest_se) = *estimates.iter().min_by(|a, b| a.1.total_cmp(&b.1))?;
    let agrees =
        |&&(_, s, se): &&(&str, f64, f64)| s <= lowest * (1.0 + 3.0 * f64::hypot(se, lowest_se));
    let pooled: Vec<&(&str, f64, f64)> = estimates.iter().filter(agrees).collect();
    let weight = |se: f64| 1.0 / (se * se);
    let total: f64 = pooled.iter().map(|e| weight(e.2)).sum();
    Some(ChannelNoise {
        channel: channel.to_string(),
        sigma: pooled.iter().map(|e| weight(e.2) * e.1).sum::<f64>() / total,
        relative_error: total.sqrt().recip(),
        pooled: pooled.iter().map(|e| e.0.to_string()).collect(),
    })
}

/// The noise of every channel of every experiment ([`channel_noise`]; a channel no
/// experiment lets us estimate keeps each file's own estimate).
pub fn noise_map(exps: &[Experiment], channels: &[String]) -> NoiseMap {
    let mut m = NoiseMap::new();
    for c in channels {
        let sensor = channel_noise(exps, c);
        for e in exps {
            let Some(col) = e.table.column(c) else {
                continue;
            };
            let sigma = sensor
                .as_ref()
                .map_or_else(|| noise_level(col), |s| s.sigma);
            m.insert((e.name.clone(), c.clone()), sigma);
        }
    }
    m
}

fn channel_fit(
    name: &str,
    quantity: Quantity,
    sim: &[f64],
    meas: &[f64],
    noise: f64,
) -> ChannelFit {
    let n = sim.len().min(meas.len());
    let (mut se, mut max_e) = (0.0, 0.0f64);
    for k in 0..n {
        let e = sim[k] - meas[k];
        se += e * e;
        max_e = max_e.max(e.abs());
    }
    let rms = (se / n.max(1) as f64).sqrt();
    let (lo, hi) = meas[..n]
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let range = hi - lo;
    let ms = mean(meas[..n].iter().copied());
    let ss = mean(sim[..n].iter().copied());
    let (mut cov, mut vm, mut vs) = (0.0, 0.0, 0.0);
    for k in 0..n {
        let (a, b) = (meas[k] - ms, sim[k] - ss);
        cov += a * b;
        vm += a * a;
        vs += b * b;
    }
    let correlation = if vm > 0.0 && vs > 0.0 {
        cov / (vm * vs).sqrt()
    } else {
        0.0
    };
    ChannelFit {
        channel: name.into(),
        quantity,
        nrmse: if range > 0.0 { rms / range } else { rms },
        rms,
        max_error: max_e,
        correlation,
        noise,
        chi2: se / (noise * noise),
        n,
    }
}

/// A fixed noise level per channel name (None: estimate it from the data).
pub type NoiseOf<'a> = dyn Fn(&str) -> Option<f64> + 'a;

/// Compares a simulated trace with the experiment's measured columns (the outports that
/// have one). `noise` optionally fixes the noise level per channel name.
pub fn compare_trace(
    exp: &Experiment,
    trace: &Trace,
    noise: Option<&NoiseOf<'_>>,
) -> ExperimentFit {
    let mut fit = ExperimentFit {
        name: exp.name.clone(),
        channels: Vec::new(),
        time: trace.time.clone(),
        measured: Vec::new(),
        simulated: Vec::new(),
    };
    for (c, name) in trace.names.iter().enumerate() {
        let Some(meas) = exp.table.column(name) else {
            continue;
        };
        let sigma = noise
            .and_then(|f| f(name))
            .unwrap_or_else(|| noise_level(meas));
        fit.channels.push(channel_fit(
            name,
            trace.quantities[c],
            &trace.values[c],
            meas,
            sigma,
        ));
        fit.measured.push(meas.to_vec());
        fit.simulated.push(trace.values[c].clone());
    }
    fit
}

/// Simulates every experiment (in parallel) and compares.
pub fn compare(
    model: &Model,
    registry: &Registry,
    overrides: &Scope,
    exps: &[Experiment],
    sim: &Simulation,
) -> Result<Comparison> {
    let noise = noise_map(exps, &model.diagram.outport_names());
    let fits: Vec<ExperimentFit> = exps
        .par_iter()
        .map(|e| {
            let noise = |c: &str| noise.get(&(e.name.clone(), c.to_string())).copied();
            run_experiment(model, registry, overrides, e, sim)
                .map(|tr| compare_trace(e, &tr, Some(&noise)))
        })
        .collect::<Result<_>>()?;
    Ok(summarise(fits))
}

/// Totals over experiments.
pub fn summarise(experiments: Vec<ExperimentFit>) -> Comparison {
    let error = mean(
        experiments
            .iter()
            .flat_map(|e| e.channels.iter().map(|c| c.nrmse)),
    );
    let chi2 = experiments
        .iter()
        .flat_map(|e| e.channels.iter().map(|c| c.chi2))
        .sum();
    let n = experiments
        .iter()
        .flat_map(|e| e.channels.iter().map(|c| c.n))
        .sum();
    Comparison {
        experiments,
        error,
        chi2,
        n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_level_recovers_white_noise_on_a_smooth_signal() {
        // deterministic pseudo-random normal noise (Box-Muller on an LCG)
        let mut s: u64 = 42;
        let mut uni = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let sigma = 1e4;
        let y: Vec<f64> = (0..20000)
            .map(|k| {
                let t = k as f64 * 1e-3;
                let g = (-2.0 * uni().ln()).sqrt() * (2.0 * std::f64::consts::PI * uni()).cos();
                3e6 + 1e6 * (2.0 * std::f64::consts::PI * 0.5 * t).sin() + sigma * g
            })
            .collect();
        let est = noise_level(&y);
        assert!((est / sigma - 1.0).abs() < 0.05, "estimated {est}");
    }

    #[test]
    fn quantised_signal_gets_its_resolution_as_noise_floor() {
        let q = 2.5e-5;
        let y: Vec<f64> = (0..1000)
            .map(|k| ((k as f64 * 1e-6) / q).round() * q)
            .collect();
        let est = noise_level(&y);
        assert!((est - q / 12f64.sqrt()).abs() < 1e-12, "{est}");
    }

    fn experiment(name: &str, y: Vec<f64>) -> Experiment {
        let time = (0..y.len()).map(|k| k as f64 * 1e-3).collect();
        let mut columns = indexmap::IndexMap::new();
        columns.insert("p".to_string(), y);
        Experiment::new(
            name,
            crate::io::Table::from_si(&format!("{name}.csv"), time, columns),
        )
    }

    #[test]
    fn a_channel_takes_its_sensor_noise_from_its_smoothest_experiment() {
        let noise = crate::freq::tests::gauss(4000, 3);
        let smooth: Vec<f64> = noise.iter().map(|g| 1e4 * g).collect();
        // chatter at 240 Hz sampled at 1 kHz: its own fourth differences dwarf the noise
        let rough: Vec<f64> = noise
            .iter()
            .enumerate()
            .map(|(k, g)| 2e5 * (std::f64::consts::TAU * 0.24 * k as f64).sin() + 1e4 * g)
            .collect();
        assert!(noise_level(&rough) > 5e4);
        let flat = experiment("hold", vec![3e6; 4000]);
        let short = experiment("blip", vec![3e6, 3.1e6, 3e6]);
        let exps = [
            experiment("sweep", smooth),
            experiment("sine", rough),
            flat,
            short,
        ];
        let m = noise_map(&exps, &["p".to_string()]);
        for e in ["sweep", "sine", "hold", "blip"] {
            let sigma = m[&(e.to_string(), "p".to_string())];
            assert!((sigma / 1e4 - 1.0).abs() < 0.05, "{e}: {sigma}");
        }
    }

    #[test]
    fn channel_figures_match_hand_computation() {
        let meas = [0.0, 1.0, 2.0, 3.0];
        let sim = [0.5, 1.0, 2.0, 3.5];
        let f = channel_fit("x", Quantity::Position, &sim, &meas, 0.5);
        assert!((f.rms - (0.5f64 / 4.0).sqrt()).abs() < 1e-12);
        assert!((f.nrmse - f.rms / 3.0).abs() < 1e-12);
        assert_eq!(f.max_error, 0.5);
        assert!((f.chi2 - 2.0).abs() < 1e-12);
        assert!((f.correlation - 5.0 / 26.25f64.sqrt()).abs() < 1e-12);
    }
}
