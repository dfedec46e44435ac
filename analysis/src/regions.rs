//! Where a model fails: the residuals of a fit split by time window, by operating
//! condition (command amplitude, velocity reversals, low speed, high load pressure, spool
//! near null) and by frequency band, each compared with the rest of the record. The
//! regions where the error concentrates come back ranked, each with a plain sentence.
//!
//! The ratio of a region is its RMS residual over the RMS residual of the rest of the
//! record (floored at the channel's noise level, so a rest that is pure noise does not
//! inflate it). For a frequency band it is the residual relative to the measured signal
//! in the band (capped at 100 %) over the relative residual of the whole record. A
//! region counts only when the ratio exceeds `min_ratio` and its
//! residual stands above the noise.

use crate::experiment::Experiment;
use crate::freq::hann;
use crate::metrics::{ChannelFit, Comparison, ExperimentFit};
use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;
use serde::Serialize;
use servoscope_engine::units::Quantity;

/// Thresholds of the region search.
#[derive(Clone, Debug, Serialize)]
pub struct RegionOptions {
    /// Time window length (s).
    pub window: f64,
    /// Smallest ratio reported.
    pub min_ratio: f64,
    /// A region's RMS residual must exceed this many noise levels.
    pub noise_factor: f64,
    /// Smallest share of the samples a condition must cover.
    pub min_fraction: f64,
    /// Large amplitude: |input - initial value| above this share of its peak.
    pub large_amplitude: f64,
    /// Small amplitude: |input - initial value| below this share of its peak.
    pub small_amplitude: f64,
    /// Low speed: |v| below this share of the peak speed.
    pub low_speed: f64,
    /// Half width (s) of the span around a velocity reversal.
    pub reversal_window: f64,
    /// High load pressure: |pa - pb| above this share of its peak.
    pub high_load: f64,
    /// Spool near null: |xv| below this share of its peak.
    pub spool_null: f64,
    /// Most regions returned per experiment (time windows: at most 3 per channel).
    pub max_regions: usize,
    /// Noise levels (channel, SI) that replace the ones estimated from the data.
    pub noise: Vec<(String, f64)>,
}

impl Default for RegionOptions {
    fn default() -> Self {
        RegionOptions {
            window: 0.1,
            min_ratio: 1.5,
            noise_factor: 1.5,
            min_fraction: 0.02,
            large_amplitude: 0.5,
            small_amplitude: 0.2,
            low_speed: 0.1,
            reversal_window: 0.02,
            high_load: 0.5,
            spool_null: 0.1,
            max_regions: 20,
            noise: Vec::new(),
        }
    }
}

/// What a region is.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum RegionKind {
    /// A stretch of time.
    Time,
    /// A whole experiment against the other experiments.
    Experiment,
    /// The named input far from its initial value.
    LargeAmplitude { signal: String },
    /// The named input near its initial value.
    SmallAmplitude { signal: String },
    /// Around the sign changes of the measured velocity.
    VelocityReversal,
    /// Slow motion (rest included).
    LowSpeed,
    /// Large |pa - pb|.
    HighLoadPressure,
    /// Spool near its centre.
    SpoolNearNull,
    /// A frequency band (Hz).
    Band { f_lo: f64, f_hi: f64 },
}

/// One place where the model fails.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Region {
    pub experiment: String,
    pub channel: String,
    pub kind: RegionKind,
    /// Time span covered (s): the window, or the first and last sample of a condition.
    pub t_start: f64,
    pub t_end: f64,
    /// The stretches of time where the condition holds (for shading plots).
    pub spans: Vec<(f64, f64)>,
    /// RMS residual in the region over that of the rest (see the module doc).
    pub ratio: f64,
    /// RMS residual in the region and in the rest (channel units, SI).
    pub rms: f64,
    pub rms_rest: f64,
    /// The channel's noise level.
    pub noise: f64,
    /// Share of the samples in the region.
    pub fraction: f64,
    /// A plain sentence.
    pub text: String,
}

/// The noise level of a channel: the override in `opts`, else the estimate.
fn noise_of(opts: &RegionOptions, ch: &ChannelFit) -> f64 {
    opts.noise
        .iter()
        .find(|(n, _)| *n == ch.channel)
        .map_or(ch.noise, |(_, v)| *v)
}

fn fmt_ratio(r: f64) -> String {
    if r < 10.0 {
        format!("{r:.1}x")
    } else {
        format!("{r:.0}x")
    }
}

fn fmt_hz(f: f64) -> String {
    if f >= 10.0 {
        format!("{f:.0} Hz")
    } else if f >= 1.0 {
        format!("{f:.1} Hz").replace(".0 Hz", " Hz")
    } else {
        format!("{f:.2} Hz")
    }
}

/// Median sample interval, if the time base is usable.
fn sample_interval(t: &[f64]) -> Option<f64> {
    if t.len() < 8 {
        return None;
    }
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let mid = d.len() / 2;
    d.select_nth_unstable_by(mid, f64::total_cmp);
    let dt = d[mid];
    (dt > 0.0 && dt.is_finite()).then_some(dt)
}

/// Contiguous runs of `mask` as time spans (at most `max`, the longest first kept in
/// time order).
fn spans(t: &[f64], mask: &[bool], max: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut k = 0;
    while k < mask.len() {
        if mask[k] {
            let s = k;
            while k < mask.len() && mask[k] {
                k += 1;
            }
            out.push((t[s], t[k - 1]));
        } else {
            k += 1;
        }
    }
    if out.len() > max {
        out.sort_by(|a, b| (b.1 - b.0).total_cmp(&(a.1 - a.0)));
        out.truncate(max);
        out.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    out
}

/// The residual statistics of a masked condition.
struct Split {
    rms: f64,
    rms_rest: f64,
    ratio: f64,
    fraction: f64,
}

fn split(e: &[f64], mask: &[bool], noise: f64, opts: &RegionOptions) -> Option<Split> {
    let n = e.len();
    let (mut si, mut ni, mut so, mut no) = (0.0, 0usize, 0.0, 0usize);
    for (v, &m) in e.iter().zip(mask) {
        if m {
            si += v * v;
            ni += 1;
        } else {
            so += v * v;
            no += 1;
        }
    }
    let min_n = 10usize.max((opts.min_fraction * n as f64).ceil() as usize);
    if ni < min_n || no < 10 {
        return None;
    }
    let rms = (si / ni as f64).sqrt();
    let rms_rest = (so / no as f64).sqrt();
    let ratio = rms / rms_rest.max(noise).max(f64::MIN_POSITIVE);
    (ratio > opts.min_ratio && rms > opts.noise_factor * noise).then_some(Split {
        rms,
        rms_rest,
        ratio,
        fraction: ni as f64 / n as f64,
    })
}

/// Centred moving average over `h` samples each side.
fn smooth(y: &[f64], h: usize) -> Vec<f64> {
    let n = y.len();
    let mut c = vec![0.0; n + 1];
    for k in 0..n {
        c[k + 1] = c[k] + y[k];
    }
    (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(h), (k + h + 1).min(n));
            (c[b] - c[a]) / (b - a) as f64
        })
        .collect()
}

/// Velocity from a position record: smoothed over ~5 ms, central differences.
fn velocity(x: &[f64], dt: f64) -> Vec<f64> {
    let n = x.len();
    let h = ((0.0025 / dt).round() as usize).max(1);
    let xs = smooth(x, h);
    (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(h), (k + h).min(n - 1));
            if b > a {
                (xs[b] - xs[a]) / ((b - a) as f64 * dt)
            } else {
                0.0
            }
        })
        .collect()
}

fn peak_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, a| m.max(a.abs()))
}

/// A named condition: its kind, mask and the phrase used in sentences.
struct Condition {
    kind: RegionKind,
    mask: Vec<bool>,
    phrase: String,
}

fn conditions(
    fit: &ExperimentFit,
    inputs: &[(String, Vec<f64>)],
    n: usize,
    dt: f64,
    opts: &RegionOptions,
) -> Vec<Condition> {
    let mut out = Vec::new();
    for (name, c) in inputs {
        if c.len() < n {
            continue;
        }
        let dev: Vec<f64> = c[..n].iter().map(|v| (v - c[0]).abs()).collect();
        let d = peak_abs(&dev);
        if d <= 0.0 || !d.is_finite() {
            continue;
        }
        out.push(Condition {
            kind: RegionKind::LargeAmplitude {
                signal: name.clone(),
            },
            mask: dev.iter().map(|v| *v > opts.large_amplitude * d).collect(),
            phrase: format!("at large {name}"),
        });
        out.push(Condition {
            kind: RegionKind::SmallAmplitude {
                signal: name.clone(),
            },
            mask: dev.iter().map(|v| *v < opts.small_amplitude * d).collect(),
            phrase: format!("at small {name}"),
        });
    }
    let find = |name: &str| fit.channels.iter().position(|c| c.channel == name);
    // the rod position: "x", else the first position channel that is not the spool
    let pos = find("x").or_else(|| {
        fit.channels
            .iter()
            .position(|c| c.quantity == Quantity::Position && c.channel != "xv")
    });
    if let Some(p) = pos {
        let v = velocity(&fit.measured[p][..n], dt);
        let vmax = peak_abs(&v);
        // the speed must stand clear of the differentiated noise
        let h = (0.0025 / dt).round().max(1.0);
        let v_noise = std::f64::consts::SQRT_2 * noise_of(opts, &fit.channels[p])
            / (2.0 * h + 1.0).sqrt()
            / (2.0 * h * dt);
        if vmax > 20.0 * v_noise && vmax.is_finite() {
            let thr = 0.1 * vmax;
            let mut state = 0i8;
            let mut last = 0usize;
            let mut reversal = vec![false; n];
            let half = (opts.reversal_window / dt).round() as usize;
            for (k, &vk) in v.iter().enumerate() {
                let s = if vk > thr {
                    1
                } else if vk < -thr {
                    -1
                } else {
                    0
                };
                if s != 0 {
                    if state != 0 && s != state {
                        let mid = (last + k) / 2;
                        for r in reversal
                            .iter_mut()
                            .take((mid + half + 1).min(n))
                            .skip(mid.saturating_sub(half))
                        {
                            *r = true;
                        }
                    }
                    state = s;
                    last = k;
                }
            }
            out.push(Condition {
                kind: RegionKind::VelocityReversal,
                mask: reversal,
                phrase: "at velocity reversals".into(),
            });
            out.push(Condition {
                kind: RegionKind::LowSpeed,
                mask: v.iter().map(|v| v.abs() < opts.low_speed * vmax).collect(),
                phrase: "at low speed".into(),
            });
        }
    }
    if let (Some(a), Some(b)) = (find("pa"), find("pb")) {
        let pl: Vec<f64> = fit.measured[a][..n]
            .iter()
            .zip(&fit.measured[b][..n])
            .map(|(a, b)| a - b)
            .collect();
        let pmax = peak_abs(&pl);
        if pmax > 10.0 * (noise_of(opts, &fit.channels[a]) + noise_of(opts, &fit.channels[b])) {
            out.push(Condition {
                kind: RegionKind::HighLoadPressure,
                mask: pl.iter().map(|p| p.abs() > opts.high_load * pmax).collect(),
                phrase: "at high load pressure".into(),
            });
        }
    }
    if let Some(s) = find("xv") {
        let xv = &fit.measured[s][..n];
        let xmax = peak_abs(xv);
        if xmax > 10.0 * noise_of(opts, &fit.channels[s]) {
            out.push(Condition {
                kind: RegionKind::SpoolNearNull,
                mask: xv
                    .iter()
                    .map(|x| x.abs() < opts.spool_null * xmax)
                    .collect(),
                phrase: "with the spool near null".into(),
            });
        }
    }
    out
}

/// Band edges on a 1-2-5 sequence from the first edge above 4 frequency bins to Nyquist.
fn band_edges(df: f64, nyquist: f64) -> Vec<f64> {
    let mut edges = vec![0.0];
    let mut decade = 10f64.powf((4.0 * df).log10().floor());
    'outer: loop {
        for m in [1.0, 2.0, 5.0] {
            let e = m * decade;
            if e >= nyquist {
                break 'outer;
            }
            if e >= 4.0 * df {
                edges.push(e);
            }
        }
        decade *= 10.0;
    }
    edges.push(nyquist * (1.0 + 1e-9));
    edges
}

fn band_regions(
    fit: &ExperimentFit,
    c: usize,
    n: usize,
    dt: f64,
    opts: &RegionOptions,
) -> Vec<Region> {
    if n < 64 {
        return Vec::new();
    }
    let ch = &fit.channels[c];
    let noise = noise_of(opts, ch);
    let w = hann(n);
    let sw2: f64 = w.iter().map(|v| v * v).sum();
    let fft = FftPlanner::<f64>::new().plan_fft_forward(n);
    let meas = &fit.measured[c][..n];
    let my = meas.iter().sum::<f64>() / n as f64;
    let mut e: Vec<Complex64> = (0..n)
        .map(|k| Complex64::new((fit.simulated[c][k] - meas[k]) * w[k], 0.0))
        .collect();
    let mut y: Vec<Complex64> = (0..n)
        .map(|k| Complex64::new((meas[k] - my) * w[k], 0.0))
        .collect();
    fft.process(&mut e);
    fft.process(&mut y);
    let nb = n / 2 + 1;
    let df = 1.0 / (n as f64 * dt);
    let edges = band_edges(df, 0.5 / dt);
    let nbands = edges.len() - 1;
    if nbands < 3 {
        return Vec::new();
    }
    let (mut pe, mut py, mut bins) = (vec![0.0; nbands], vec![0.0; nbands], vec![0usize; nbands]);
    for k in 0..nb {
        let f = k as f64 * df;
        let b = edges
            .partition_point(|&x| x <= f)
            .saturating_sub(1)
            .min(nbands - 1);
        pe[b] += e[k].norm_sqr();
        py[b] += y[k].norm_sqr();
        bins[b] += 1;
    }
    let noise_bin = noise * noise * sw2;
    // relative residual of a set of bands, sqrt(Pe / max(Py, noise)), at most 1: beyond,
    // the model's output there is simply wrong; also the band's residual and noise power
    let rel = |sel: &dyn Fn(usize) -> bool| {
        let (mut e, mut y, mut nbin) = (0.0, 0.0, 0usize);
        for b in (0..nbands).filter(|&b| sel(b)) {
            e += pe[b];
            y += py[b];
            nbin += bins[b];
        }
        let floor = (nbin as f64 * noise_bin).max(f64::MIN_POSITIVE);
        (
            (e / y.max(floor)).sqrt().min(1.0),
            e,
            nbin as f64 * noise_bin,
        )
    };
    let (r_all, _, _) = rel(&|_| true);
    if r_all <= 0.0 {
        return Vec::new();
    }
    let flagged: Vec<bool> = (0..nbands)
        .map(|b| {
            let (r_in, e_in, n_in) = rel(&|x| x == b);
            bins[b] > 0 && r_in > opts.min_ratio * r_all && e_in > opts.noise_factor.powi(2) * n_in
        })
        .collect();
    let mut out = Vec::new();
    for (lo, hi) in flagged_runs(&flagged) {
        let (r_in, e_in, _) = rel(&|x| x >= lo && x < hi);
        let (_, e_out, _) = rel(&|x| x < lo || x >= hi);
        let ratio = r_in / r_all;
        if ratio <= opts.min_ratio || hi - lo == nbands {
            continue;
        }
        let (f_lo, f_hi) = (edges[lo], edges[hi].min(0.5 / dt));
        let where_ = if hi == nbands {
            format!("above {}", fmt_hz(f_lo))
        } else if lo == 0 {
            format!("below {}", fmt_hz(f_hi))
        } else {
            format!("between {} and {}", fmt_hz(f_lo), fmt_hz(f_hi))
        };
        let nbin_in: usize = bins[lo..hi].iter().sum();
        let scale = 2.0 / (n as f64 * sw2); // one-sided band power to mean square
        let pct = |r: f64| {
            if r >= 1.0 {
                ">= 100 %".to_string()
            } else {
                format!("{:.2} %", 100.0 * r)
            }
        };
        out.push(Region {
            experiment: fit.name.clone(),
            channel: ch.channel.clone(),
            kind: RegionKind::Band { f_lo, f_hi },
            t_start: fit.time[0],
            t_end: fit.time[n - 1],
            spans: Vec::new(),
            ratio,
            rms: (e_in * scale).sqrt(),
            rms_rest: (e_out * scale).sqrt(),
            noise,
            fraction: nbin_in as f64 / nb as f64,
            text: format!(
                "{} error {} larger {where_} in {}: {} of the measured signal there, {} overall",
                ch.channel,
                fmt_ratio(ratio),
                fit.name,
                pct(r_in),
                pct(r_all)
            ),
        });
    }
    out
}

fn time_regions(
    fit: &ExperimentFit,
    c: usize,
    e: &[f64],
    dt: f64,
    opts: &RegionOptions,
) -> Vec<Region> {
    let n = e.len();
    let ch = &fit.channels[c];
    let w = ((opts.window / dt).round() as usize).max(2);
    if n < 3 * w {
        return Vec::new();
    }
    let nwin = n / w;
    let mut flagged = vec![false; nwin];
    for (i, f) in flagged.iter_mut().enumerate() {
        let mask: Vec<bool> = (0..n).map(|k| k / w == i).collect();
        *f = split(e, &mask, noise_of(opts, ch), opts).is_some();
    }
    let mut out = Vec::new();
    for (s, i) in flagged_runs(&flagged) {
        let (k0, k1) = (s * w, if i == nwin { n } else { i * w });
        let mask: Vec<bool> = (0..n).map(|k| k >= k0 && k < k1).collect();
        if let Some(sp) = split(e, &mask, noise_of(opts, ch), opts) {
            let (t0, t1) = (fit.time[k0], fit.time[k1 - 1]);
            out.push(Region {
                experiment: fit.name.clone(),
                channel: ch.channel.clone(),
                kind: RegionKind::Time,
                t_start: t0,
                t_end: t1,
                spans: vec![(t0, t1)],
                ratio: sp.ratio,
                rms: sp.rms,
                rms_rest: sp.rms_rest,
                noise: noise_of(opts, ch),
                fraction: sp.fraction,
                text: format!(
                    "{} error {} larger in {t0:.2}-{t1:.2} s of {}",
                    ch.channel,
                    fmt_ratio(sp.ratio),
                    fit.name
                ),
            });
        }
    }
    out.sort_by(|a, b| b.ratio.total_cmp(&a.ratio));
    out.truncate(3);
    out
}

/// The runs of consecutive `true`s in `flagged`, as `lo..hi` index ranges.
fn flagged_runs(flagged: &[bool]) -> Vec<(usize, usize)> {
    let mut runs = Vec::new();
    let mut i = 0;
    while i < flagged.len() {
        if !flagged[i] {
            i += 1;
            continue;
        }
        let lo = i;
        while i < flagged.len() && flagged[i] {
            i += 1;
        }
        runs.push((lo, i));
    }
    runs
}

/// The regions of one experiment where the residual concentrates, ranked by ratio.
/// `inputs` are the experiment's input columns (e.g. `x_cmd`, `f_load`) on the fit's
/// time base; channels named `x`, `xv`, `pa` and `pb` enable the velocity, spool and
/// load pressure conditions. Empty for short or degenerate records.
pub fn failure_regions(
    fit: &ExperimentFit,
    inputs: &[(String, Vec<f64>)],
    opts: &RegionOptions,
) -> Vec<Region> {
    let Some(dt) = sample_interval(&fit.time) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let n_all = fit
        .measured
        .iter()
        .chain(&fit.simulated)
        .map(|v| v.len())
        .fold(fit.time.len(), usize::min);
    if n_all < 8
        || fit.channels.len() != fit.measured.len()
        || fit.measured.len() != fit.simulated.len()
    {
        return out;
    }
    let conds = conditions(fit, inputs, n_all, dt, opts);
    for c in 0..fit.channels.len() {
        let e: Vec<f64> = (0..n_all)
            .map(|k| fit.simulated[c][k] - fit.measured[c][k])
            .collect();
        if e.iter().any(|v| !v.is_finite()) {
            continue;
        }
        let ch = &fit.channels[c];
        for cond in &conds {
            if let Some(sp) = split(&e, &cond.mask, noise_of(opts, ch), opts) {
                let sp_t = spans(&fit.time[..n_all], &cond.mask, 50);
                out.push(Region {
                    experiment: fit.name.clone(),
                    channel: ch.channel.clone(),
                    kind: cond.kind.clone(),
                    t_start: sp_t.first().map_or(fit.time[0], |s| s.0),
                    t_end: sp_t.last().map_or(fit.time[n_all - 1], |s| s.1),
                    spans: sp_t,
                    ratio: sp.ratio,
                    rms: sp.rms,
                    rms_rest: sp.rms_rest,
                    noise: noise_of(opts, ch),
                    fraction: sp.fraction,
                    text: format!(
                        "{} error {} larger {} in {}",
                        ch.channel,
                        fmt_ratio(sp.ratio),
                        cond.phrase,
                        fit.name
                    ),
                });
            }
        }
        out.extend(time_regions(fit, c, &e, dt, opts));
        out.extend(band_regions(fit, c, n_all, dt, opts));
    }
    rank(out, opts.max_regions)
}

/// Experiments whose error (NRMSE) on a channel is well above that of the other
/// experiments with the channel, e.g. "pa error 3.2x larger in load_hold than in the
/// other experiments".
pub fn experiment_regions(fits: &[ExperimentFit], opts: &RegionOptions) -> Vec<Region> {
    let mut out = Vec::new();
    for (i, fit) in fits.iter().enumerate() {
        for ch in &fit.channels {
            let others: Vec<f64> = fits
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .filter_map(|(_, f)| f.channels.iter().find(|c| c.channel == ch.channel))
                .map(|c| c.nrmse)
                .filter(|v| v.is_finite())
                .collect();
            if others.is_empty() || !ch.nrmse.is_finite() {
                continue;
            }
            let rest = others.iter().sum::<f64>() / others.len() as f64;
            let ratio = ch.nrmse / rest.max(f64::MIN_POSITIVE);
            if ratio > opts.min_ratio && ch.rms > opts.noise_factor * noise_of(opts, ch) {
                out.push(Region {
                    experiment: fit.name.clone(),
                    channel: ch.channel.clone(),
                    kind: RegionKind::Experiment,
                    t_start: fit.time.first().copied().unwrap_or(0.0),
                    t_end: fit.time.last().copied().unwrap_or(0.0),
                    spans: Vec::new(),
                    ratio,
                    rms: ch.rms,
                    rms_rest: f64::NAN,
                    noise: noise_of(opts, ch),
                    fraction: 1.0,
                    text: format!(
                        "{} error {} larger in {} than in the other experiments (NRMSE {:.2} % vs {:.2} %)",
                        ch.channel,
                        fmt_ratio(ratio),
                        fit.name,
                        100.0 * ch.nrmse,
                        100.0 * rest
                    ),
                });
            }
        }
    }
    rank(out, opts.max_regions)
}

/// Sorts regions by decreasing ratio and keeps the first `max`.
pub fn rank(mut regions: Vec<Region>, max: usize) -> Vec<Region> {
    regions.sort_by(|a, b| b.ratio.total_cmp(&a.ratio));
    regions.truncate(max);
    regions
}

/// Which regions a comparison shows: the search thresholds, and how many regions are
/// kept, frequency bands counted apart so that they do not crowd out the rest.
#[derive(Clone, Debug, Serialize)]
pub struct RegionPolicy {
    pub options: RegionOptions,
    /// Most regions kept that are not frequency bands.
    pub max_regions: usize,
    /// Most frequency bands kept.
    pub max_bands: usize,
}

impl Default for RegionPolicy {
    fn default() -> Self {
        RegionPolicy {
            options: RegionOptions::default(),
            max_regions: 8,
            max_bands: 3,
        }
    }
}

/// Where the model of a comparison fails: the regions of every experiment (the
/// experiments' columns named in `inports` are its inputs) and between experiments,
/// strongest first within the two families of `policy`, the bands after the rest.
pub fn comparison_regions(
    cmp: &Comparison,
    exps: &[Experiment],
    inports: &[String],
    policy: &RegionPolicy,
) -> Vec<Region> {
    let opts = &policy.options;
    let mut all = Vec::new();
    for fit in &cmp.experiments {
        let Some(exp) = exps.iter().find(|e| e.name == fit.name) else {
            continue;
        };
        let inputs: Vec<(String, Vec<f64>)> = inports
            .iter()
            .filter_map(|n| exp.table.column(n).map(|c| (n.clone(), c.to_vec())))
            .collect();
        all.extend(failure_regions(fit, &inputs, opts));
    }
    all.extend(experiment_regions(&cmp.experiments, opts));
    let (bands, rest): (Vec<Region>, Vec<Region>) = all
        .into_iter()
        .partition(|r| matches!(r.kind, RegionKind::Band { .. }));
    let mut out = rank(rest, policy.max_regions);
    out.extend(rank(bands, policy.max_bands));
    out
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::freq::tests::gauss;
    use std::f64::consts::PI;

    fn channel(name: &str, q: Quantity, sim: &[f64], meas: &[f64], noise: f64) -> ChannelFit {
        let rms = (sim
            .iter()
            .zip(meas)
            .map(|(s, m)| (s - m).powi(2))
            .sum::<f64>()
            / sim.len() as f64)
            .sqrt();
        let range = meas.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - meas.iter().cloned().fold(f64::INFINITY, f64::min);
        ChannelFit {
            channel: name.into(),
            quantity: q,
            nrmse: rms / range,
            rms,
            max_error: 0.0,
            correlation: 1.0,
            noise,
            chi2: 0.0,
            n: sim.len(),
        }
    }

    /// A 1 kHz, 4 s sine test: x follows x_cmd with a lag; the "model" misses a dead
    /// zone at velocity reversals (its x error grows where v changes sign), and pa has a
    /// high-frequency error.
    pub(crate) fn synthetic_fit() -> (ExperimentFit, Vec<(String, Vec<f64>)>) {
        let n = 4000;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
        let cmd: Vec<f64> = t
            .iter()
            .map(|t| 5e-3 * (2.0 * PI * 0.5 * t).sin())
            .collect();
        let noise_x = 2e-6;
        let g = gauss(n, 5);
        let xm: Vec<f64> = t
            .iter()
            .zip(&g)
            .map(|(t, g)| 5e-3 * (2.0 * PI * 0.5 * (t - 0.01)).sin() + noise_x * g)
            .collect();
        // the model differs near reversals (cos ~ 0 at the sine's peaks = reversals)
        let xs: Vec<f64> = t
            .iter()
            .map(|t| {
                let ph = 2.0 * PI * 0.5 * (t - 0.01);
                5e-3 * ph.sin() + 4e-5 * ph.sin().signum() * (-(ph.cos() / 0.1).powi(2)).exp()
            })
            .collect();
        let gp = gauss(n, 6);
        let pm: Vec<f64> = t
            .iter()
            .zip(&gp)
            .map(|(t, g)| 3e6 + 1e6 * (2.0 * PI * 0.5 * t).cos() + 1e4 * g)
            .collect();
        let ps: Vec<f64> = t
            .iter()
            .zip(&pm)
            .map(|(t, p)| p + 1e5 * (2.0 * PI * 60.0 * t).sin())
            .collect();
        let fit = ExperimentFit {
            name: "sine_low".into(),
            channels: vec![
                channel("x", Quantity::Position, &xs, &xm, noise_x),
                channel("pa", Quantity::Pressure, &ps, &pm, 1e4),
            ],
            time: t,
            measured: vec![xm, pm],
            simulated: vec![xs, ps],
        };
        (fit, vec![("x_cmd".into(), cmd)])
    }

    #[test]
    fn flagged_runs_are_the_maximal_true_stretches() {
        let f = [true, true, false, true, false, false, true];
        assert_eq!(flagged_runs(&f), [(0, 2), (3, 4), (6, 7)]);
        assert!(flagged_runs(&[false, false]).is_empty());
    }

    #[test]
    fn finds_reversal_error_and_high_frequency_error() {
        let (fit, inputs) = synthetic_fit();
        let r = failure_regions(&fit, &inputs, &RegionOptions::default());
        assert!(!r.is_empty());
        let rev = r
            .iter()
            .find(|r| r.channel == "x" && r.kind == RegionKind::VelocityReversal)
            .expect("reversal region");
        assert!(
            rev.ratio > 3.0 && rev.text.contains("velocity reversals"),
            "{rev:?}"
        );
        let band = r
            .iter()
            .find(|r| r.channel == "pa" && matches!(r.kind, RegionKind::Band { f_lo, f_hi } if f_lo <= 60.0 && f_hi >= 60.0))
            .expect("pa band region");
        assert!(band.ratio > 5.0, "{band:?}");
        // ranked
        assert!(r.windows(2).all(|w| w[0].ratio >= w[1].ratio));
        // a noise level that covers the errors leaves nothing to report
        let loud = RegionOptions {
            noise: vec![("x".into(), 1.0), ("pa".into(), 1e9)],
            ..Default::default()
        };
        assert!(failure_regions(&fit, &inputs, &loud).is_empty());
        assert!(r.iter().all(|r| r.ratio > 1.5));
    }

    #[test]
    fn a_model_that_is_off_by_noise_only_has_no_region() {
        let (mut fit, inputs) = synthetic_fit();
        let g = gauss(fit.time.len(), 9);
        fit.simulated[0] = fit.measured[0]
            .iter()
            .zip(&g)
            .map(|(m, g)| m + 2e-6 * g)
            .collect();
        fit.simulated[1] = fit.measured[1]
            .iter()
            .zip(&g)
            .map(|(m, g)| m - 1e4 * g)
            .collect();
        let r = failure_regions(&fit, &inputs, &RegionOptions::default());
        assert!(r.is_empty(), "{r:#?}");
    }

    #[test]
    fn a_time_window_of_error_is_found() {
        let (mut fit, inputs) = synthetic_fit();
        for k in 2000..2150 {
            fit.simulated[1][k] = fit.measured[1][k] + 2e5;
        }
        let r = failure_regions(&fit, &inputs, &RegionOptions::default());
        let tw = r
            .iter()
            .find(|r| r.channel == "pa" && r.kind == RegionKind::Time)
            .expect("time region");
        assert!(tw.t_start >= 1.9 && tw.t_end <= 2.3, "{tw:?}");
    }

    #[test]
    fn experiments_are_compared_and_degenerate_fits_give_nothing() {
        let (a, _) = synthetic_fit();
        let mut b = a.clone();
        b.name = "load_hold".into();
        b.channels[1].nrmse *= 4.0;
        let r = experiment_regions(&[a.clone(), b], &RegionOptions::default());
        assert_eq!(r.len(), 1);
        assert!(
            r[0].text.starts_with("pa error 4.0x larger in load_hold"),
            "{}",
            r[0].text
        );
        let empty = ExperimentFit {
            name: "e".into(),
            channels: vec![],
            time: vec![],
            measured: vec![],
            simulated: vec![],
        };
        assert!(failure_regions(&empty, &[], &RegionOptions::default()).is_empty());
        let mut short = a;
        short.time.truncate(5);
        assert!(failure_regions(&short, &[], &RegionOptions::default()).is_empty());
    }
}
