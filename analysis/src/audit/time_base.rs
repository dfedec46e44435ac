//! The time base of a record: its sample period, jitter and gaps.

use super::{Check, Finding};
use crate::experiment::Experiment;

/// A step longer than this many periods is a gap.
const GAP: f64 = 1.5;
/// Jitter (largest deviation of a step from the period) tolerated, as a fraction of it.
const JITTER: f64 = 0.01;

/// The sample period of `time` (the median step) and what departs from it.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeBase {
    pub period: f64,
    /// Largest deviation of a step from the period, gaps left out (s).
    pub jitter: f64,
    /// Steps longer than [`GAP`] periods: (time before the gap, its length).
    pub gaps: Vec<(f64, f64)>,
}

impl TimeBase {
    /// None for fewer than two samples.
    pub fn of(time: &[f64]) -> Option<TimeBase> {
        let steps: Vec<f64> = time.windows(2).map(|w| w[1] - w[0]).collect();
        if steps.is_empty() {
            return None;
        }
        let mut sorted = steps.clone();
        sorted.sort_by(f64::total_cmp);
        let period = sorted[sorted.len() / 2];
        let gaps = time
            .windows(2)
            .filter(|w| w[1] - w[0] > GAP * period)
            .map(|w| (w[0], w[1] - w[0]))
            .collect();
        let jitter = steps
            .iter()
            .filter(|s| **s <= GAP * period)
            .fold(0.0f64, |m, s| m.max((s - period).abs()));
        Some(TimeBase {
            period,
            jitter,
            gaps,
        })
    }

    pub fn uniform(&self) -> bool {
        self.gaps.is_empty() && self.jitter <= JITTER * self.period
    }

    fn words(&self) -> String {
        let mut text = format!(
            "period {} ({})",
            seconds(self.period),
            hertz(1.0 / self.period)
        );
        if self.jitter > JITTER * self.period {
            text += &format!(", steps vary by up to {}", seconds(self.jitter));
        }
        if let Some(&(at, len)) = self.gaps.iter().max_by(|a, b| a.1.total_cmp(&b.1)) {
            text += &format!(
                ", {} gap{}, the longest {} after t = {at:.3} s",
                self.gaps.len(),
                if self.gaps.len() == 1 { "" } else { "s" },
                seconds(len)
            );
        }
        if self.uniform() {
            text += ", uniform";
        }
        text
    }
}

/// The time-base finding of one experiment.
pub fn check(exp: &Experiment) -> Finding {
    let (consistent, text) = match TimeBase::of(&exp.table.time) {
        Some(tb) => (tb.uniform(), tb.words()),
        None => (false, "fewer than two samples".to_string()),
    };
    Finding {
        check: Check::TimeBase,
        subject: exp.name.clone(),
        consistent,
        text,
    }
}

fn seconds(s: f64) -> String {
    if s < 1.0 {
        format!("{:.3} ms", 1e3 * s)
    } else {
        format!("{s:.3} s")
    }
}

fn hertz(f: f64) -> String {
    if f >= 999.5 {
        format!("{:.4} kHz", f / 1e3)
    } else {
        format!("{f:.4} Hz")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_uniform_kilohertz_record_has_no_gaps() {
        let t: Vec<f64> = (0..2000).map(|i| i as f64 * 1e-3).collect();
        let tb = TimeBase::of(&t).unwrap();
        assert!((tb.period - 1e-3).abs() < 1e-12);
        assert!(tb.uniform(), "{tb:?}");
        assert_eq!(tb.words(), "period 1.000 ms (1.0000 kHz), uniform");
    }

    #[test]
    fn gaps_and_jitter_are_found_and_located() {
        let mut t: Vec<f64> = (0..1000).map(|i| i as f64 * 1e-3).collect();
        // 4 samples lost after t = 0.5 s, and one late stamp.
        t.drain(501..505);
        t[100] += 0.3e-3;
        let tb = TimeBase::of(&t).unwrap();
        assert_eq!(tb.gaps.len(), 1);
        assert!((tb.gaps[0].0 - 0.5).abs() < 1e-12);
        assert!((tb.gaps[0].1 - 5e-3).abs() < 1e-12);
        assert!((tb.jitter - 0.3e-3).abs() < 1e-9);
        assert!(!tb.uniform());
        let words = tb.words();
        assert!(
            words.contains("1 gap, the longest 5.000 ms after t = 0.500 s"),
            "{words}"
        );
        assert!(words.contains("steps vary by up to 0.300 ms"), "{words}");
    }
}
