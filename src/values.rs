//! Typed values of the command-line arguments. clap parses every `--set`, `--at`,
//! `--map`, `--effect` and `--only` with these before any command runs, so the commands
//! receive values, never the raw strings.

use servoscope_analysis::io::ColumnMap;
use servoscope_engine::effect::Effect;
use servoscope_engine::expr::{eval, Scope};

/// `NAME=VALUE`: a parameter override (`--set`) or an inport value (`--at`); the value is
/// SI or an expression with a unit (`1000 psi`).
#[derive(Clone, Debug, PartialEq)]
pub struct Assignment {
    pub name: String,
    pub value: f64,
}

pub fn assignment(text: &str) -> Result<Assignment, String> {
    let (name, value) = text
        .split_once('=')
        .ok_or_else(|| "expected NAME=VALUE".to_string())?;
    let name = name.trim();
    if name.is_empty() {
        return Err("NAME is empty; expected NAME=VALUE".into());
    }
    Ok(Assignment {
        name: name.to_string(),
        value: eval(value, &Scope::new()).map_err(|e| e.to_string())?,
    })
}

/// Assignments as a scope of SI values; a later one of the same name wins.
pub fn scope(assignments: &[Assignment]) -> Scope {
    assignments
        .iter()
        .map(|a| (a.name.clone(), a.value))
        .collect()
}

/// A time step or interval: a positive, finite number of seconds or an expression with a
/// unit (`0.5 ms`).
pub fn positive_seconds(text: &str) -> Result<f64, String> {
    let v = eval(text, &Scope::new()).map_err(|e| e.to_string())?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("must be a positive time in seconds, got {v}"))
    }
}

/// `NAME=COLUMN[:UNIT]`.
pub fn column_map(text: &str) -> Result<ColumnMap, String> {
    text.parse()
        .map_err(|e: servoscope_engine::Error| e.to_string())
}

/// An effect id of the catalog.
pub fn effect(id: &str) -> Result<Effect, String> {
    servoscope_blocks::effects::find_effect(id)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assignments_take_si_values_or_units() {
        let a = assignment(" beta = 1.1e9").unwrap();
        assert_eq!((a.name.as_str(), a.value), ("beta", 1.1e9));
        let p = assignment("p_s=100 bar").unwrap();
        assert!((p.value - 1e7).abs() < 1e-6, "{p:?}");
        assert!(assignment("beta").unwrap_err().contains("NAME=VALUE"));
        assert!(assignment("=3").is_err());
        let later = scope(&[assignment("k=1").unwrap(), assignment("k=2").unwrap()]);
        assert_eq!(later["k"], 2.0);
    }

    #[test]
    fn steps_are_positive_seconds() {
        assert_eq!(positive_seconds("1e-3").unwrap(), 1e-3);
        assert!((positive_seconds("0.5 ms").unwrap() - 5e-4).abs() < 1e-15);
        for bad in ["0", "-1e-3", "1/0"] {
            let e = positive_seconds(bad).unwrap_err();
            assert!(e.contains("positive time"), "{bad}: {e}");
        }
    }

    #[test]
    fn unknown_effects_get_a_suggestion() {
        assert_eq!(effect("sensor_lag").unwrap().id, "sensor_lag");
        let e = effect("sensor_lgs").unwrap_err();
        assert!(e.contains("did you mean 'sensor_lag'"), "{e}");
    }
}
