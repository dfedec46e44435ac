//! Frequency responses from time data: the H1 estimator with Welch averaging (Hann
//! window, 50 % overlap), the coherence, a coherence gate (Hussain's validity mask), and
//! the comparison of a model's response with a measured one, bin by bin; and the
//! short-time magnitude spectra a phase-free fit compares.

use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;
use serde::Serialize;

/// A frequency response: gain, unwrapped phase and coherence per frequency.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Frf {
    /// Frequencies (Hz), increasing.
    pub freq: Vec<f64>,
    /// Gain |H| (output units per input unit, linear).
    pub mag: Vec<f64>,
    /// Phase (deg), unwrapped along frequency.
    pub phase: Vec<f64>,
    /// Magnitude-squared coherence in [0, 1] (1 for analytic responses).
    pub coherence: Vec<f64>,
    /// Segments averaged (0 for an analytic response). The coherence of few averages is
    /// biased towards 1 (exactly 1 for one segment): use 8 or more.
    pub averages: usize,
}

/// Fewest averages for which [`Frf::gate`] trusts the coherence.
pub const MIN_AVERAGES: usize = 4;

impl Frf {
    /// Number of frequency bins.
    pub fn len(&self) -> usize {
        self.freq.len()
    }
    /// True when the response has no bin.
    pub fn is_empty(&self) -> bool {
        self.freq.is_empty()
    }
    /// Gain in dB (20 log10 |H|).
    pub fn mag_db(&self) -> Vec<f64> {
        self.mag
            .iter()
            .map(|m| 20.0 * m.max(1e-300).log10())
            .collect()
    }
    /// A response from complex values at the given frequencies (coherence 1).
    pub fn from_complex(freq: &[f64], h: &[Complex64]) -> Frf {
        let n = freq.len().min(h.len());
        let phase = unwrap_deg(
            &h[..n]
                .iter()
                .map(|z| z.arg().to_degrees())
                .collect::<Vec<_>>(),
        );
        Frf {
            freq: freq[..n].to_vec(),
            mag: h[..n].iter().map(|z| z.norm()).collect(),
            phase,
            coherence: vec![1.0; n],
            averages: 0,
        }
    }
    /// The bins whose coherence is at least `min_coherence` (e.g. 0.9 or 0.95). An
    /// estimate of fewer than [`MIN_AVERAGES`] segments keeps no bin: its coherence
    /// says nothing.
    pub fn gate(&self, min_coherence: f64) -> Frf {
        let trusted = self.averages == 0 || self.averages >= MIN_AVERAGES;
        self.select(|k| trusted && self.coherence[k] >= min_coherence)
    }
    /// The bins with `f_lo <= f <= f_hi`.
    pub fn band(&self, f_lo: f64, f_hi: f64) -> Frf {
        self.select(|k| self.freq[k] >= f_lo && self.freq[k] <= f_hi)
    }
    /// The bins `k` for which `keep(k)` holds.
    fn select(&self, keep: impl Fn(usize) -> bool) -> Frf {
        let keep: Vec<usize> = (0..self.len()).filter(|&k| keep(k)).collect();
        Frf {
            freq: keep.iter().map(|&k| self.freq[k]).collect(),
            mag: keep.iter().map(|&k| self.mag[k]).collect(),
            phase: keep.iter().map(|&k| self.phase[k]).collect(),
            coherence: keep.iter().map(|&k| self.coherence[k]).collect(),
            averages: self.averages,
        }
    }
}

/// Unwraps a phase sequence in degrees (jumps above 180 deg are folded).
pub fn unwrap_deg(phase: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(phase.len());
    let mut offset = 0.0f64;
    for (k, &p) in phase.iter().enumerate() {
        if k > 0 {
            let d = p + offset - out[k - 1];
            offset -= 360.0 * (d / 360.0).round();
        }
        out.push(p + offset);
    }
    out
}

/// Periodic Hann window of length n.
pub fn hann(n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / n as f64).cos())
        .collect()
}

/// Short-time spectrum of `y`: for each Hann-windowed segment of `len` samples (50 %
/// overlap) its windowed mean, then the magnitudes of its bins 1 ... len/2, scaled so
/// that white noise of unit variance gives values of order one. Neither sees where in a
/// segment the cycles of an oscillation a few bins or more above DC fall. Empty when `y`
/// is shorter than a segment.
pub fn short_time_magnitudes(y: &[f64], len: usize) -> Vec<f64> {
    if len < 4 || y.len() < len {
        return Vec::new();
    }
    let w = hann(len);
    let norm = w.iter().map(|v| v * v).sum::<f64>().sqrt();
    let sum_w = w.iter().sum::<f64>();
    let fft = FftPlanner::<f64>::new().plan_fft_forward(len);
    let mut buf = vec![Complex64::new(0.0, 0.0); len];
    let mut out = Vec::with_capacity((y.len() / (len / 2)) * (len / 2 + 1));
    let mut start = 0;
    while start + len <= y.len() {
        let seg = &y[start..start + len];
        let mean = seg.iter().zip(&w).map(|(v, wk)| v * wk).sum::<f64>() / sum_w;
        for (b, (v, wk)) in buf.iter_mut().zip(seg.iter().zip(&w)) {
            *b = Complex64::new((v - mean) * wk, 0.0);
        }
        fft.process(&mut buf);
        out.push(mean * sum_w / norm);
        out.extend(buf[1..=len / 2].iter().map(|c| c.norm() / norm));
        start += len / 2;
    }
    out
}

/// Welch-averaged auto and cross spectra (unscaled: only their ratios are used).
struct Spectra {
    segments: usize,
    suu: Vec<f64>,
    syy: Vec<f64>,
    suy: Vec<Complex64>,
}

fn welch(input: &[f64], output: &[f64], nseg: usize) -> Option<Spectra> {
    let n = input.len().min(output.len());
    if nseg < 4
        || n < nseg
        || input[..n]
            .iter()
            .chain(&output[..n])
            .any(|v| !v.is_finite())
    {
        return None;
    }
    let step = (nseg / 2).max(1);
    let w = hann(nseg);
    let fft = FftPlanner::<f64>::new().plan_fft_forward(nseg);
    let nb = nseg / 2 + 1;
    let mut s = Spectra {
        segments: 0,
        suu: vec![0.0; nb],
        syy: vec![0.0; nb],
        suy: vec![Complex64::new(0.0, 0.0); nb],
    };
    let mut bu = vec![Complex64::new(0.0, 0.0); nseg];
    let mut by = bu.clone();
    let mut start = 0;
    while start + nseg <= n {
        let (u, y) = (&input[start..start + nseg], &output[start..start + nseg]);
        let (mu, my) = (
            u.iter().sum::<f64>() / nseg as f64,
            y.iter().sum::<f64>() / nseg as f64,
        );
        for k in 0..nseg {
            bu[k] = Complex64::new((u[k] - mu) * w[k], 0.0);
            by[k] = Complex64::new((y[k] - my) * w[k], 0.0);
        }
        fft.process(&mut bu);
        fft.process(&mut by);
        for k in 0..nb {
            s.suu[k] += bu[k].norm_sqr();
            s.syy[k] += by[k].norm_sqr();
            s.suy[k] += bu[k].conj() * by[k];
        }
        start += step;
        s.segments += 1;
    }
    Some(s)
}

/// H1 frequency response output/input from time series sampled at `fs` (Hz): Welch
/// averaging over Hann-windowed segments of `nseg` samples with 50 % overlap, segment
/// means removed, the DC bin and bins without input power left out. Empty when the data
/// is shorter than one segment or `nseg < 4`.
pub fn frf(input: &[f64], output: &[f64], fs: f64, nseg: usize) -> Frf {
    let Some(s) = welch(input, output, nseg) else {
        return Frf::default();
    };
    if fs.is_nan() || fs <= 0.0 {
        return Frf::default();
    }
    let peak = s.suu.iter().cloned().fold(0.0, f64::max);
    let mut out = Frf {
        averages: s.segments,
        ..Frf::default()
    };
    let mut raw_phase = Vec::new();
    for k in 1..s.suu.len() {
        if s.suu[k].is_nan() || s.suu[k] <= 1e-14 * peak {
            continue;
        }
        let h = s.suy[k] / s.suu[k];
        out.freq.push(k as f64 * fs / nseg as f64);
        out.mag.push(h.norm());
        raw_phase.push(h.arg().to_degrees());
        let c = if s.syy[k] > 0.0 {
            s.suy[k].norm_sqr() / (s.suu[k] * s.syy[k])
        } else {
            0.0
        };
        out.coherence.push(c.clamp(0.0, 1.0));
    }
    out.phase = unwrap_deg(&raw_phase);
    out
}

/// Magnitude-squared coherence between two series (Welch, as [`frf`]), with its
/// frequencies (Hz). Empty on degenerate input.
pub fn coherence(input: &[f64], output: &[f64], fs: f64, nseg: usize) -> (Vec<f64>, Vec<f64>) {
    let r = frf(input, output, fs, nseg);
    (r.freq, r.coherence)
}

/// How measured frequency responses are estimated and when one is worth showing.
#[derive(Clone, Debug, Serialize)]
pub struct FrfSettings {
    /// Welch segment length (samples) of the H1 estimate.
    pub segment: usize,
    /// Coherence below which a measured bin is not trusted.
    pub min_coherence: f64,
    /// A response is shown only with more coherent bins than this.
    pub min_coherent_bins: usize,
}

impl Default for FrfSettings {
    fn default() -> Self {
        FrfSettings {
            segment: 1024,
            min_coherence: 0.9,
            min_coherent_bins: 8,
        }
    }
}

/// A model response against a measured one, on the measured frequencies that the
/// model covers.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FrfComparison {
    /// Frequencies (Hz).
    pub freq: Vec<f64>,
    /// Model gain minus measured gain (dB).
    pub d_mag_db: Vec<f64>,
    /// Model phase minus measured phase (deg), folded into (-180, 180].
    pub d_phase_deg: Vec<f64>,
    /// RMS of the gain difference (dB).
    pub rms_mag_db: f64,
    /// RMS of the phase difference (deg).
    pub rms_phase_deg: f64,
    /// Largest absolute gain difference (dB) and its frequency (Hz).
    pub max_mag_db: (f64, f64),
    /// Largest absolute phase difference (deg) and its frequency (Hz).
    pub max_phase_deg: (f64, f64),
}

/// Linear interpolation of `y(x)` at `xq` in log frequency; None outside the range.
fn interp_log(x: &[f64], y: &[f64], xq: f64) -> Option<f64> {
    if x.is_empty() || xq < x[0] || xq > x[x.len() - 1] {
        return None;
    }
    let i = x.partition_point(|&v| v < xq);
    if i == 0 || x[i] == xq {
        return Some(y[i]);
    }
    let (x0, x1) = (x[i - 1], x[i]);
    let s = if x0 > 0.0 && x1 > 0.0 && xq > 0.0 {
        (xq / x0).ln() / (x1 / x0).ln()
    } else {
        (xq - x0) / (x1 - x0)
    };
    Some(y[i - 1] + s * (y[i] - y[i - 1]))
}

/// Compares a model response with a measured one (gate the measured one first): the
/// model is interpolated (log frequency) onto the measured bins it spans.
pub fn compare_frf(model: &Frf, measured: &Frf) -> FrfComparison {
    let mut c = FrfComparison::default();
    let model_db = model.mag_db();
    let meas_db = measured.mag_db();
    for (k, &f) in measured.freq.iter().enumerate() {
        let (Some(m_db), Some(m_ph)) = (
            interp_log(&model.freq, &model_db, f),
            interp_log(&model.freq, &model.phase, f),
        ) else {
            continue;
        };
        let dp = m_ph - measured.phase[k];
        c.freq.push(f);
        c.d_mag_db.push(m_db - meas_db[k]);
        c.d_phase_deg
            .push(dp - 360.0 * ((dp - 180.0) / 360.0).ceil());
    }
    let rms = |v: &[f64]| {
        if v.is_empty() {
            0.0
        } else {
            (v.iter().map(|a| a * a).sum::<f64>() / v.len() as f64).sqrt()
        }
    };
    let max_at = |v: &[f64]| {
        v.iter()
            .zip(&c.freq)
            .fold((0.0, f64::NAN), |(m, fm), (&d, &f)| {
                if d.abs() > m {
                    (d.abs(), f)
                } else {
                    (m, fm)
                }
            })
    };
    c.rms_mag_db = rms(&c.d_mag_db);
    c.rms_phase_deg = rms(&c.d_phase_deg);
    c.max_mag_db = max_at(&c.d_mag_db);
    c.max_phase_deg = max_at(&c.d_phase_deg);
    c
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Deterministic standard normal samples (Box-Muller on an LCG).
    pub(crate) fn gauss(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed
            .wrapping_mul(2862933555777941757)
            .wrapping_add(3037000493);
        let mut uni = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| (-2.0 * uni().ln()).sqrt() * (2.0 * std::f64::consts::PI * uni()).cos())
            .collect()
    }

    #[test]
    fn short_time_magnitudes_ignore_the_phase_and_scale_noise_to_one() {
        let tone = |f: f64, phase: f64| -> Vec<f64> {
            (0..2048)
                .map(|k| 0.5 + (std::f64::consts::TAU * f * k as f64 / 1000.0 + phase).sin())
                .collect()
        };
        let (a, b) = (
            short_time_magnitudes(&tone(240.0, 0.0), 128),
            short_time_magnitudes(&tone(240.0, 2.0), 128),
        );
        assert_eq!(a.len(), 31 * 65);
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        let peak = a.iter().cloned().fold(0.0, f64::max);
        assert!(worst < 1e-3 * peak, "{worst} against {peak}");
        // the peak sits at bin 240 Hz * 128 / 1000 Hz = 30.72 (entry 31 of a segment)
        let first = &a[..65];
        let at = (1..65)
            .max_by(|&i, &j| first[i].total_cmp(&first[j]))
            .unwrap();
        assert_eq!(at, 31);
        // but they see the frequency: 1 Hz is an eighth of a bin
        let detuned = short_time_magnitudes(&tone(241.0, 0.0), 128);
        assert!(detuned
            .iter()
            .zip(&a)
            .any(|(x, y)| (x - y).abs() > 0.05 * peak));
        let g = gauss(128 * 200, 9);
        let m = short_time_magnitudes(&g, 128);
        let power = m.iter().map(|v| v * v).sum::<f64>() / m.len() as f64;
        assert!((power - 1.0).abs() < 0.05, "white noise: {power}");
        assert!(short_time_magnitudes(&g[..100], 128).is_empty());
    }

    fn first_order(u: &[f64], a: f64) -> Vec<f64> {
        let mut y = vec![0.0; u.len()];
        for k in 0..u.len() {
            y[k] = a * if k > 0 { y[k - 1] } else { 0.0 } + (1.0 - a) * u[k];
        }
        y
    }

    #[test]
    fn h1_recovers_a_first_order_filter() {
        let (fs, a) = (1000.0, 0.9);
        let u = gauss(1 << 15, 1);
        let y = first_order(&u, a);
        let r = frf(&u, &y, fs, 1024);
        assert_eq!(r.len(), 512);
        for k in 0..r.len() {
            let w = 2.0 * std::f64::consts::PI * r.freq[k] / fs;
            let h = Complex64::new(1.0 - a, 0.0)
                / (Complex64::new(1.0, 0.0) - a * Complex64::from_polar(1.0, -w));
            let db = 20.0 * (r.mag[k] / h.norm()).log10();
            assert!(db.abs() < 0.2, "f {} dB err {db}", r.freq[k]);
            assert!(
                (r.phase[k] - h.arg().to_degrees()).abs() < 2.0,
                "f {} phase {} vs {}",
                r.freq[k],
                r.phase[k],
                h.arg().to_degrees()
            );
            assert!(r.coherence[k] > 0.99, "coherence {}", r.coherence[k]);
        }
    }

    #[test]
    fn output_noise_lowers_the_coherence_and_the_gate_drops_bins() {
        let u = gauss(1 << 14, 2);
        let e = gauss(1 << 14, 3);
        let y: Vec<f64> = first_order(&u, 0.95)
            .iter()
            .zip(&e)
            .map(|(y, e)| y + 0.1 * e)
            .collect();
        let r = frf(&u, &y, 1000.0, 512);
        let mean_c = r.coherence.iter().sum::<f64>() / r.len() as f64;
        assert!(mean_c < 0.9, "{mean_c}");
        // the low-frequency bins, where the filter passes, keep a high coherence
        assert!(r.coherence[0] > 0.9, "{}", r.coherence[0]);
        assert_eq!(r.averages, 63);
        let g = r.gate(0.9);
        assert!(!g.is_empty() && g.len() < r.len());
        // two segments: coherence near 1 everywhere, and not trusted
        let two = frf(&u[..1024], &y[..1024], 1000.0, 512);
        assert_eq!(two.averages, 3);
        assert!(two.gate(0.9).is_empty());
        assert!(g.coherence.iter().all(|&c| c >= 0.9));
    }

    #[test]
    fn degenerate_input_gives_an_empty_response() {
        assert!(frf(&[], &[], 1000.0, 256).is_empty());
        assert!(frf(&[1.0; 100], &[2.0; 100], 1000.0, 256).is_empty());
        assert!(frf(&[1.0; 1000], &[2.0; 1000], 1000.0, 256).is_empty()); // no input power
        assert!(frf(&[1.0; 10], &[1.0; 10], 1000.0, 2).is_empty());
    }

    #[test]
    fn unwrap_and_compare() {
        assert_eq!(
            unwrap_deg(&[170.0, -170.0, -10.0]),
            vec![170.0, 190.0, 350.0]
        );
        let f = vec![1.0, 2.0, 4.0, 8.0];
        let h: Vec<Complex64> = f
            .iter()
            .map(|&f| Complex64::from_polar(1.0, -(f * 40.0f64).to_radians()))
            .collect();
        let model = Frf::from_complex(&f, &h);
        let mut meas = model.clone();
        meas.mag
            .iter_mut()
            .for_each(|m| *m *= 10f64.powf(-1.0 / 20.0));
        meas.phase.iter_mut().for_each(|p| *p += 5.0 + 360.0);
        let c = compare_frf(&model, &meas);
        assert_eq!(c.freq.len(), 4);
        assert!(c.d_mag_db.iter().all(|d| (d - 1.0).abs() < 1e-9));
        assert!(
            c.d_phase_deg.iter().all(|d| (d + 5.0).abs() < 1e-9),
            "{:?}",
            c.d_phase_deg
        );
        assert!((c.rms_mag_db - 1.0).abs() < 1e-9);
    }
}
