//! The parameter view a block builder reads from: values from the diagram, evaluated
//! against the model-level parameters, with defaults, range checks and clear errors.

use crate::diagram::ParamValue;
use crate::expr::{eval, Expr, Scope};
use indexmap::IndexMap;
use std::cell::RefCell;

/// A parameter a builder declared as it read it: name, default, SI unit and meaning
/// (the palette, the inspector and `servoscope blocks` list these). Numbers carry a
/// unit (`"1"` when dimensionless); text and choices carry none (`""`).
#[derive(Clone, Debug, PartialEq)]
pub struct ParamUse {
    pub name: String,
    pub default: ParamValue,
    pub unit: String,
    pub description: String,
}

/// Parameters of one block instance.
pub struct Params<'a> {
    values: &'a IndexMap<String, ParamValue>,
    scope: &'a Scope,
    used: RefCell<Vec<ParamUse>>,
}

/// Error of a block builder: which parameter (if any) and what is wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamError {
    pub param: Option<String>,
    pub message: String,
}

impl ParamError {
    pub fn new(param: &str, message: impl Into<String>) -> Self {
        ParamError {
            param: Some(param.into()),
            message: message.into(),
        }
    }
    pub fn general(message: impl Into<String>) -> Self {
        ParamError {
            param: None,
            message: message.into(),
        }
    }
}

pub type ParamResult<T> = Result<T, ParamError>;

impl<'a> Params<'a> {
    pub fn new(values: &'a IndexMap<String, ParamValue>, scope: &'a Scope) -> Self {
        Params {
            values,
            scope,
            used: RefCell::new(Vec::new()),
        }
    }

    fn mark(&self, name: &str, default: ParamValue, unit: &str, description: &str) {
        self.used.borrow_mut().push(ParamUse {
            name: name.into(),
            default,
            unit: unit.into(),
            description: description.into(),
        });
    }

    /// A number in `unit` (SI); an expression string is evaluated against the model
    /// parameters.
    pub fn number(
        &self,
        name: &str,
        default: f64,
        unit: &str,
        description: &str,
    ) -> ParamResult<f64> {
        self.mark(name, ParamValue::Number(default), unit, description);
        self.read_number(name, default)
    }

    fn read_number(&self, name: &str, default: f64) -> ParamResult<f64> {
        let v = match self.values.get(name) {
            None => default,
            Some(ParamValue::Number(v)) => *v,
            Some(ParamValue::Text(t)) => {
                eval(t, self.scope).map_err(|e| ParamError::new(name, e))?
            }
            Some(_) => return Err(ParamError::new(name, "expected a number or an expression")),
        };
        if !v.is_finite() {
            return Err(ParamError::new(name, format!("must be finite, got {v}")));
        }
        Ok(v)
    }

    /// A number inside `[lo, hi]`.
    pub fn number_in(
        &self,
        name: &str,
        default: f64,
        (lo, hi): (f64, f64),
        unit: &str,
        description: &str,
    ) -> ParamResult<f64> {
        let v = self.number(name, default, unit, description)?;
        if v < lo || v > hi {
            return Err(ParamError::new(
                name,
                format!("must be in [{lo}, {hi}], got {v}"),
            ));
        }
        Ok(v)
    }

    /// A strictly positive number (areas, volumes, masses, time constants).
    pub fn positive(
        &self,
        name: &str,
        default: f64,
        unit: &str,
        description: &str,
    ) -> ParamResult<f64> {
        let v = self.number(name, default, unit, description)?;
        if v <= 0.0 {
            return Err(ParamError::new(name, format!("must be > 0, got {v}")));
        }
        Ok(v)
    }

    /// A number >= 0 (damping, leakage coefficients, friction forces).
    pub fn non_negative(
        &self,
        name: &str,
        default: f64,
        unit: &str,
        description: &str,
    ) -> ParamResult<f64> {
        let v = self.number(name, default, unit, description)?;
        if v < 0.0 {
            return Err(ParamError::new(name, format!("must be >= 0, got {v}")));
        }
        Ok(v)
    }

    /// A whole number >= `min` (dimensionless).
    pub fn count(
        &self,
        name: &str,
        default: usize,
        min: usize,
        description: &str,
    ) -> ParamResult<usize> {
        let v = self.number(name, default as f64, "1", description)?;
        if v.fract() != 0.0 || v < min as f64 {
            return Err(ParamError::new(
                name,
                format!("must be a whole number >= {min}, got {v}"),
            ));
        }
        Ok(v as usize)
    }

    /// A list of numbers (each entry may also be given as one expression string `"[..]"`).
    pub fn list(
        &self,
        name: &str,
        default: &[f64],
        unit: &str,
        description: &str,
    ) -> ParamResult<Vec<f64>> {
        self.mark(name, ParamValue::List(default.to_vec()), unit, description);
        match self.values.get(name) {
            None => Ok(default.to_vec()),
            Some(ParamValue::List(v)) => Ok(v.clone()),
            Some(ParamValue::Number(v)) => Ok(vec![*v]),
            Some(ParamValue::Text(t)) => t
                .trim()
                .trim_start_matches('[')
                .trim_end_matches(']')
                .split(',')
                .map(|s| eval(s, self.scope).map_err(|e| ParamError::new(name, e)))
                .collect(),
            Some(ParamValue::Table(_)) => Err(ParamError::new(
                name,
                "expected a list of numbers, got a table",
            )),
        }
    }

    /// A table (rows of numbers), for 2-D lookup tables.
    pub fn table(
        &self,
        name: &str,
        default: &[Vec<f64>],
        unit: &str,
        description: &str,
    ) -> ParamResult<Vec<Vec<f64>>> {
        self.mark(name, ParamValue::Table(default.to_vec()), unit, description);
        match self.values.get(name) {
            None => Ok(default.to_vec()),
            Some(ParamValue::Table(v)) => Ok(v.clone()),
            Some(ParamValue::List(v)) => Ok(vec![v.clone()]),
            Some(_) => Err(ParamError::new(name, "expected a table of numbers")),
        }
    }

    /// A text value (mode names, column names, file paths).
    pub fn text(&self, name: &str, default: &str, description: &str) -> ParamResult<String> {
        self.mark(name, ParamValue::Text(default.into()), "", description);
        match self.values.get(name) {
            None => Ok(default.into()),
            Some(ParamValue::Text(t)) => Ok(t.clone()),
            Some(_) => Err(ParamError::new(name, "expected text")),
        }
    }

    /// An expression of the variables `vars` (a block's inputs) and the model's
    /// parameters, parsed once.
    pub fn expression(
        &self,
        name: &str,
        default: &str,
        vars: &[&str],
        description: &str,
    ) -> ParamResult<Expr> {
        let text = self.text(name, default, description)?;
        Expr::parse(&text, vars, self.scope).map_err(|e| ParamError::new(name, e))
    }

    /// One of a fixed set of words.
    pub fn choice(
        &self,
        name: &str,
        default: &str,
        allowed: &[&str],
        description: &str,
    ) -> ParamResult<String> {
        let v = self.text(name, default, description)?;
        if !allowed.contains(&v.as_str()) {
            return Err(ParamError::new(
                name,
                format!(
                    "must be one of {}, got '{v}'{}",
                    allowed.join(", "),
                    crate::suggest::did_you_mean(&v, allowed.iter().copied())
                ),
            ));
        }
        Ok(v)
    }

    /// A flag given as 0/1 (or an expression).
    pub fn flag(&self, name: &str, default: bool, description: &str) -> ParamResult<bool> {
        let default = if default { 1.0 } else { 0.0 };
        Ok(self.number(name, default, "0/1", description)? != 0.0)
    }

    /// Whether the diagram gives this parameter (for optional features).
    pub fn has(&self, name: &str) -> bool {
        self.values.contains_key(name)
    }

    /// Everything the builder asked for, in order.
    pub fn used(&self) -> Vec<ParamUse> {
        self.used.borrow().clone()
    }

    /// Names given in the diagram that the builder never read.
    pub fn unknown(&self) -> Vec<String> {
        let used = self.used.borrow();
        self.values
            .keys()
            .filter(|k| !used.iter().any(|u| &u.name == *k))
            .cloned()
            .collect()
    }
}
