//! What a sweep records of one output: its step-response figures.

/// Band around the final value that counts as settled: 2 % of the change.
const SETTLING_BAND: f64 = 0.02;

/// Below this fraction of its range, the change from the first to the last value is none.
const NO_STEP: f64 = 1e-3;

/// Figures of one output over a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepMetrics {
    pub final_value: f64,
    pub max: f64,
    pub rms: f64,
    /// Peak beyond the final value, in the direction of the change, as a percentage of
    /// the change from the first value; `None` where the output ends where it started
    /// (within 0.1 % of its range).
    pub overshoot: Option<f64>,
    /// Time from the start after which the output stays within 2 % of the change around
    /// its final value; `None` where the output does not change.
    pub settling_time: Option<f64>,
}

pub fn step_metrics(time: &[f64], y: &[f64]) -> Option<StepMetrics> {
    let (&first, &last) = (y.first()?, y.last()?);
    let max = y.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let rms = (y.iter().map(|v| v * v).sum::<f64>() / y.len() as f64).sqrt();
    let min = y.iter().copied().fold(f64::INFINITY, f64::min);
    let change = last - first;
    // A change below 0.1 % of the range is an output that came back, not a step.
    let (overshoot, settling_time) = if change.abs() > NO_STEP * (max - min) && change.is_finite() {
        let dir = change.signum();
        let peak = y.iter().map(|v| dir * (v - last)).fold(0.0, f64::max);
        let band = SETTLING_BAND * change.abs();
        let settled = match y.iter().rposition(|v| (v - last).abs() > band) {
            Some(k) => time[(k + 1).min(time.len() - 1)] - time[0],
            None => 0.0,
        };
        (Some(100.0 * peak / change.abs()), Some(settled))
    } else {
        (None, None)
    };
    Some(StepMetrics {
        final_value: last,
        max,
        rms,
        overshoot,
        settling_time,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_order_step_has_its_textbook_overshoot_and_settling_time() {
        // y = 1 - e^(-ζωt) (cos ωd t + ζ/sqrt(1-ζ²) sin ωd t): overshoot
        // exp(-πζ/sqrt(1-ζ²)) = 16.3 % at ζ = 0.5, settling (2 %) near 4/(ζω).
        let (zeta, wn) = (0.5f64, 10.0f64);
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        let time: Vec<f64> = (0..=40_000).map(|k| k as f64 * 1e-4).collect();
        let y: Vec<f64> = time
            .iter()
            .map(|t| {
                let s = zeta / (1.0 - zeta * zeta).sqrt();
                1.0 - (-zeta * wn * t).exp() * ((wd * t).cos() + s * (wd * t).sin())
            })
            .collect();
        let m = step_metrics(&time, &y).unwrap();
        let want = 100.0 * (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        assert!((m.overshoot.unwrap() - want).abs() < 1e-3, "{m:?}");
        assert!((m.max - (1.0 + want / 100.0)).abs() < 1e-5);
        let ts = m.settling_time.unwrap();
        assert!(ts > 0.6 && ts < 0.85, "{ts}");
        assert!(step_metrics(&time, &vec![3.0; time.len()])
            .unwrap()
            .overshoot
            .is_none());
    }
}
