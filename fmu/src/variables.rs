//! The FMU's variables: time, every root inport (input), every root outport (output) and
//! every model parameter (tunable parameter), in that order; a variable's value reference
//! is its index. The description writer and the runtime library both build this table
//! from the model, so they agree on every reference.

use servoscope_engine::compile::parameter_si;
use servoscope_engine::expr::Scope;
use servoscope_engine::units::parse_unit;
use servoscope_engine::{Compiled, Error, Model, Result};

/// What a variable stands for in the model.
#[derive(Clone, Debug, PartialEq)]
pub enum Role {
    Time,
    /// Root inport `k`.
    Input(usize),
    /// Root outport `k`.
    Output(usize),
    /// A model parameter, by name.
    Parameter(String),
}

/// One FMU variable (values in SI).
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    pub name: String,
    pub value_reference: u32,
    pub role: Role,
    /// SI unit symbol, empty for a dimensionless parameter.
    pub unit: String,
    pub start: Option<f64>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub description: String,
}

/// Every variable of a model's FMU.
#[derive(Clone, Debug, PartialEq)]
pub struct Variables {
    pub list: Vec<Variable>,
}

impl Variables {
    pub fn of(model: &Model, compiled: &Compiled) -> Result<Variables> {
        let mut list = Vec::new();
        let mut add = |name: &str, role, unit: &str, start, bounds: Option<(f64, f64)>, doc| {
            list.push(Variable {
                name: name.to_string(),
                value_reference: list.len() as u32,
                role,
                unit: unit.to_string(),
                start,
                min: bounds.map(|b| b.0),
                max: bounds.map(|b| b.1),
                description: doc,
            });
        };
        add(
            "time",
            Role::Time,
            "s",
            None,
            None,
            "simulation time".into(),
        );
        for (k, i) in compiled.inputs().iter().enumerate() {
            let doc = format!("root inport ({})", i.quantity.name());
            add(
                &i.name,
                Role::Input(k),
                i.quantity.si_unit(),
                Some(i.default),
                None,
                doc,
            );
        }
        for (k, o) in compiled.outputs().iter().enumerate() {
            let doc = format!("root outport ({})", o.quantity.name());
            add(
                &o.name,
                Role::Output(k),
                o.quantity.si_unit(),
                None,
                None,
                doc,
            );
        }
        let values = model.parameters(&Scope::new())?;
        for (name, p) in &model.diagram.parameters {
            let (_, bounds) = parameter_si(name, p, &values).map_err(Error::Compile)?;
            // A known unit converts to its quantity's SI unit; other strings name an SI unit.
            let unit = match parse_unit(&p.unit) {
                Some(u) => u.quantity.si_unit().to_string(),
                None => p.unit.trim().to_string(),
            };
            add(
                name,
                Role::Parameter(name.clone()),
                &unit,
                Some(values[name]),
                bounds,
                p.doc.clone(),
            );
        }
        let variables = Variables { list };
        variables.check_names()?;
        Ok(variables)
    }

    pub fn get(&self, value_reference: u32) -> Option<&Variable> {
        self.list.get(value_reference as usize)
    }

    /// FMI needs unique names: an inport, outport or parameter may not share one.
    fn check_names(&self) -> Result<()> {
        let mut seen = std::collections::BTreeSet::new();
        for v in &self.list {
            if !seen.insert(v.name.as_str()) {
                return Err(Error::Usage(format!(
                    "two FMU variables would be named '{}' (inports, outports, parameters \
                     and 'time' need distinct names): rename one",
                    v.name
                )));
            }
        }
        Ok(())
    }
}
