//! Quantisation: the step a measured channel moves in, against the resolution of the
//! model's sensor for that channel.

use super::{Check, Finding};
use crate::experiment::{sensor_quantum, Experiment};
use servoscope_engine::diagram::Diagram;
use servoscope_engine::expr::Scope;

/// Nearly all changes of a quantised signal are whole multiples of its quantum.
const WHOLE: f64 = 0.98;
/// A change counts as a whole multiple within this fraction of the quantum.
const ROUNDING: f64 = 0.02;
/// Fewer changes than this say nothing about a quantum.
const MIN_CHANGES: usize = 20;
/// Data and model resolutions agree within this fraction.
const AGREE: f64 = 0.02;

/// The quantum of `values`: the step nearly all of its changes are whole multiples of
/// (None for a signal that changes continuously or too rarely).
pub fn quantum(values: &[f64]) -> Option<f64> {
    let scale = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut changes: Vec<f64> = values
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|d| *d > 1e-12 * scale)
        .collect();
    if changes.len() < MIN_CHANGES {
        return None;
    }
    changes.sort_by(f64::total_cmp);
    let q = changes[changes.len() / 20];
    let whole = changes
        .iter()
        .filter(|d| {
            let k = *d / q;
            k.round() >= 1.0 && (k - k.round()).abs() <= ROUNDING
        })
        .count();
    (whole as f64 >= WHOLE * changes.len() as f64).then_some(q)
}

/// One finding per measured outport: its quantum in every experiment against the model's.
pub fn check(d: &Diagram, scope: &Scope, exps: &[Experiment]) -> Vec<Finding> {
    d.outport_names()
        .into_iter()
        .filter_map(|channel| {
            let found: Vec<(String, Option<f64>)> = exps
                .iter()
                .filter_map(|e| Some((e.name.clone(), quantum(e.table.column(&channel)?))))
                .collect();
            if found.is_empty() {
                return None;
            }
            let model = sensor_quantum(d, scope, &channel).filter(|q| *q > 0.0);
            Some(finding(&channel, &found, model))
        })
        .collect()
}

fn finding(channel: &str, found: &[(String, Option<f64>)], model: Option<f64>) -> Finding {
    let agrees = |q: Option<f64>| match (q, model) {
        (None, None) => true,
        (Some(a), Some(b)) => (a / b - 1.0).abs() <= AGREE,
        _ => false,
    };
    let odd: Vec<&(String, Option<f64>)> = found.iter().filter(|(_, q)| !agrees(*q)).collect();
    let model_words = match model {
        Some(q) => format!("the model's sensor resolves {q:.4e}"),
        None => "the model does not quantise it".to_string(),
    };
    let text = match odd.first() {
        None => match model {
            Some(q) => format!("steps of {q:.4e} (SI) in every experiment, as the model's sensor"),
            None => "continuous in every experiment, as in the model".to_string(),
        },
        Some((name, q)) => {
            let data = match q {
                Some(q) => format!("moves in steps of {q:.4e} (SI)"),
                None => "changes continuously".to_string(),
            };
            let more = match odd.len() {
                1 => String::new(),
                n => format!(" (and in {} more experiments)", n - 1),
            };
            format!("{data} in {name}{more}; {model_words}")
        }
    };
    Finding {
        check: Check::Quantisation,
        subject: channel.to_string(),
        consistent: odd.is_empty(),
        text,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_encoder_signal_has_its_count_as_quantum() {
        // 0.025 mm counts, in metres, with the rounding of a unit conversion.
        let q = 0.025e-3;
        let v: Vec<f64> = (0..3000)
            .map(|i| ((i as f64 * 0.013).sin() * 400.0).round() * q * (1.0 + 1e-15))
            .collect();
        let found = quantum(&v).expect("quantised");
        assert!((found / q - 1.0).abs() < 1e-9, "{found:e}");
    }

    #[test]
    fn a_continuous_signal_has_none() {
        let v: Vec<f64> = (0..3000).map(|i| (i as f64 * 0.013).sin() * 3e6).collect();
        assert_eq!(quantum(&v), None);
    }

    #[test]
    fn a_finer_quantum_than_the_model_is_reported_in_words() {
        let found = vec![("run1".to_string(), Some(0.0125e-3))];
        let f = finding("x", &found, Some(0.025e-3));
        assert!(!f.consistent);
        assert_eq!(
            f.text,
            "moves in steps of 1.2500e-5 (SI) in run1; the model's sensor resolves 2.5000e-5"
        );
        let found = vec![("run1".to_string(), Some(0.025e-3))];
        assert!(finding("x", &found, Some(0.025e-3)).consistent);
        assert!(!finding("x", &found, None).consistent);
    }
}
