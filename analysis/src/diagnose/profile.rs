//! Profiles of chi-square along one parameter, the others held.
//!
//! A refit can stop in a local minimum of a rugged chi-square: a delay moves switching
//! events across a controller's sample steps, and an encoder's counts in a position loop
//! move the held position by whole counts, so chi-square jumps where a count flips. The
//! profile over the whole range finds the basin the refit missed ([`best_on_profile`]),
//! and the profile's trend around the estimate gives an uncertainty that the curvature
//! of one basin cannot ([`sigma_on_profile`]).

use crate::fit::{best_start, FitParam, Objective};
use nalgebra::{Matrix3, Vector3};
use servoscope_engine::expr::Scope;

/// Points per level of the grid, in the parameter's normalised coordinate.
const POINTS: usize = 9;
/// Levels: each zooms onto the two grid steps around the best point so far; the last
/// grid step is 1/2048 of the range.
const LEVELS: usize = 5;

/// The best point of parameter `j`'s profile, the others held at `values`, with its
/// chi-square; None when no point simulates.
pub fn best_on_profile(
    obj: &Objective,
    params: &[FitParam],
    values: &[f64],
    j: usize,
) -> Option<(Vec<f64>, f64)> {
    let p = &params[j];
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    let mut seen: Vec<f64> = Vec::new();
    let mut best: Option<(f64, Vec<f64>, f64)> = None;
    for _ in 0..LEVELS {
        let step = (hi - lo) / (POINTS - 1) as f64;
        let grid: Vec<f64> = (0..POINTS)
            .map(|k| lo + k as f64 * step)
            .filter(|z| !seen.iter().any(|s| (s - z).abs() < 1e-12))
            .collect();
        let starts: Vec<Scope> = grid
            .iter()
            .map(|&z| [(p.name.clone(), p.value(z))].into_iter().collect())
            .collect();
        if let Some((v, chi2)) = best_start(obj, params, values, &starts) {
            if best.as_ref().is_none_or(|b| chi2 < b.2) {
                best = Some((p.coordinate(v[j]), v, chi2));
            }
        }
        seen.extend(grid);
        let z = best.as_ref()?.0;
        (lo, hi) = ((z - step).max(0.0), (z + step).min(1.0));
    }
    best.map(|(_, v, chi2)| (v, chi2))
}

/// Growth of [`sigma_on_profile`]'s window from one try to the next.
const WINDOW_GROWTH: f64 = 4.0;
/// Points of each window besides the estimate, evenly spaced over it.
const WINDOW_POINTS: usize = 8;

/// The 1-sigma uncertainty (SI) of parameter `j` at the estimate `values`, whose
/// chi-square is `chi2` and dispersion `s2` (chi-square per degree of freedom), from
/// its profile, the others held.
///
/// A parabola q(t) is fitted to the profile over a window around the estimate; its
/// roughness r is the rms scatter of the profile about it. The interval is where q stays
/// within s2 + r of its least value, and the uncertainty is the farther of the
/// interval's ends from the estimate. On a smooth chi-square r vanishes and this is the
/// curvature's classical standard error. The window starts at `start` (normalised
/// half-width) and grows until the interval lies inside it or it spans the range; a
/// profile that never rises gives the whole range.
pub fn sigma_on_profile(
    obj: &Objective,
    params: &[FitParam],
    values: &[f64],
    j: usize,
    chi2: f64,
    s2: f64,
    start: f64,
) -> f64 {
    let p = &params[j];
    let z0 = p.coordinate(values[j]);
    let mut w = start.clamp(1e-9, 1.0);
    loop {
        let (lo, hi) = ((z0 - w).max(0.0), (z0 + w).min(1.0));
        let ts: Vec<f64> = (0..=WINDOW_POINTS)
            .map(|k| lo + (hi - lo) * k as f64 / WINDOW_POINTS as f64)
            .filter(|z| (z - z0).abs() > 1e-12 * w)
            .collect();
        let sets: Vec<Vec<f64>> = ts
            .iter()
            .map(|&z| {
                let mut v = values.to_vec();
                v[j] = p.value(z);
                v
            })
            .collect();
        let mut points: Vec<(f64, f64)> = ts
            .iter()
            .zip(obj.chi2_many(params, &sets))
            .filter_map(|(z, c)| Some((z - z0, c?)))
            .collect();
        points.push((0.0, chi2));
        let spans_range = lo <= 0.0 && hi >= 1.0;
        if let Some((a, b)) =
            Trend::fit(&points, w).and_then(|q| q.interval(s2 + q.roughness, lo - z0, hi - z0))
        {
            let ends_inside = (a > lo - z0 || lo <= 0.0) && (b < hi - z0 || hi >= 1.0);
            if ends_inside {
                return a.abs().max(b.abs()).max(f64::EPSILON) * p.slope(values[j]);
            }
        }
        if spans_range {
            return p.slope(values[j]);
        }
        w = (w * WINDOW_GROWTH).min(1.0);
    }
}

/// A parabola q(t) = c0 + c1 u + c2 u^2 in u = t / scale, fitted by least squares,
/// with the rms scatter of the points about it.
struct Trend {
    c: Vector3<f64>,
    scale: f64,
    roughness: f64,
}

impl Trend {
    /// None with fewer than four points (no scatter to measure) or collinear ones.
    fn fit(points: &[(f64, f64)], scale: f64) -> Option<Trend> {
        if points.len() < 4 {
            return None;
        }
        let row = |t: f64| Vector3::new(1.0, t / scale, (t / scale).powi(2));
        let mut ata = Matrix3::zeros();
        let mut aty = Vector3::zeros();
        for &(t, y) in points {
            let a = row(t);
            ata += a * a.transpose();
            aty += a * y;
        }
        let c = ata.lu().solve(&aty)?;
        let ssr: f64 = points
            .iter()
            .map(|&(t, y)| (row(t).dot(&c) - y).powi(2))
            .sum();
        let roughness = (ssr / (points.len() - 3) as f64).sqrt();
        Some(Trend {
            c,
            scale,
            roughness,
        })
    }

    fn at(&self, t: f64) -> f64 {
        let u = t / self.scale;
        self.c[0] + self.c[1] * u + self.c[2] * u * u
    }

    /// Where in [lo, hi] q stays within `delta` of its least value there; None when q
    /// does not curve upwards.
    fn interval(&self, delta: f64, lo: f64, hi: f64) -> Option<(f64, f64)> {
        if self.c[2].is_nan() || self.c[2] <= 0.0 {
            return None;
        }
        let vertex = (-self.c[1] / (2.0 * self.c[2]) * self.scale).clamp(lo, hi);
        let least = self.at(vertex);
        // c2 u^2 + c1 u + c0 - (least + delta) = 0
        let (c0, c1, c2) = (self.c[0] - least - delta, self.c[1], self.c[2]);
        let root = (c1 * c1 - 4.0 * c2 * c0).max(0.0).sqrt();
        let u = ((-c1 - root) / (2.0 * c2), (-c1 + root) / (2.0 * c2));
        Some(((u.0 * self.scale).max(lo), (u.1 * self.scale).min(hi)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::{fit, noise_map, FitOptions};
    use crate::io::Table;
    use crate::synth::synthesize;
    use servoscope_engine::Model;

    const TONE: &str = r#"Model(
        name: "tone",
        parameters: {"f": (value: 105.0, unit: "Hz", bounds: (100.0, 140.0), doc: "frequency")},
        blocks: {"tone": (kind: "sine", params: {"amplitude": 1.0, "freq": "f"})},
        outports: [(name: "y", from: "tone.y")],
    )"#;

    /// A 0.1 s tone at 127.3 Hz: the fit from 105 Hz, 2.2 cycles out of phase over the
    /// record, stops in a side lobe; the profile lands in the main lobe.
    #[test]
    fn the_profile_finds_the_basin_a_local_fit_misses() {
        let model = Model::from_text(TONE, "tone.ron").unwrap();
        let reg = servoscope_blocks::registry();
        let sim = model.diagram.simulation.clone();
        let time: Vec<f64> = (0..=100).map(|k| k as f64 * 1e-3).collect();
        let inputs = Table::from_si("tone.csv", time, Default::default());
        let truth: Scope = [("f".to_string(), 127.3)].into_iter().collect();
        let exps = [synthesize(&model, &reg, &truth, &inputs, &[("y", 0.05)], 5, &sim).unwrap()];
        let params = crate::fit::uncertain_params(&model, None).unwrap();
        let obj = Objective::new(&model, &reg, &exps, &sim, noise_map(&exps, &["y".into()]));
        let local = fit(&obj, &params, &[105.0], &FitOptions::default(), &|_, _| {}).unwrap();
        assert!((local.values[0] - 127.3).abs() > 5.0, "{}", local.values[0]);

        let (best, chi2) = best_on_profile(&obj, &params, &local.values, 0).unwrap();
        // The last level's grid step is 40 Hz / 128.
        assert!((best[0] - 127.3).abs() < 0.4, "{}", best[0]);
        assert!(chi2 < local.chi2_after);
        assert_eq!(obj.chi2_at(&params, &best), Some(chi2));
    }

    const AMPLITUDE: &str = r#"Model(
        name: "amplitude",
        parameters: {"A": (value: 1.2, unit: "1", bounds: (0.5, 2.0), doc: "amplitude")},
        blocks: {"tone": (kind: "sine", params: {"amplitude": "A", "freq": 10.0})},
        outports: [(name: "y", from: "tone.y")],
    )"#;

    /// On a smooth chi-square the profile's interval is the curvature's: a sine's
    /// amplitude from 1001 samples with noise s is known to s / sqrt(sum sin^2).
    #[test]
    fn on_a_smooth_chi_square_the_profile_gives_the_classical_uncertainty() {
        let model = Model::from_text(AMPLITUDE, "amplitude.ron").unwrap();
        let reg = servoscope_blocks::registry();
        let sim = model.diagram.simulation.clone();
        let time: Vec<f64> = (0..=1000).map(|k| k as f64 * 1e-3).collect();
        let sum_sin2: f64 = time
            .iter()
            .map(|t| (2.0 * std::f64::consts::PI * 10.0 * t).sin().powi(2))
            .sum();
        let inputs = Table::from_si("amplitude.csv", time, Default::default());
        let truth: Scope = [("A".to_string(), 1.0)].into_iter().collect();
        let noise = 0.05;
        let exps = [synthesize(&model, &reg, &truth, &inputs, &[("y", noise)], 3, &sim).unwrap()];
        let params = crate::fit::uncertain_params(&model, None).unwrap();
        let obj = Objective::new(&model, &reg, &exps, &sim, noise_map(&exps, &["y".into()]));
        let res = fit(&obj, &params, &[1.2], &FitOptions::default(), &|_, _| {}).unwrap();
        let s2 = res.chi2_after / (res.n_residuals - 1) as f64;
        let start = 3.0 * res.std[0] / params[0].slope(res.values[0]);
        let sigma = sigma_on_profile(&obj, &params, &res.values, 0, res.chi2_after, s2, start);
        let classical = noise / sum_sin2.sqrt();
        assert!(
            (sigma / classical - 1.0).abs() < 0.1,
            "{sigma} against {classical}"
        );
        assert!(
            (sigma / res.std[0] - 1.0).abs() < 0.05,
            "{sigma} against {}",
            res.std[0]
        );
    }
}
