//! The model as the user wrote it: blocks, wires, subsystems, parameters, settings and
//! editor layout. Serialisable to and from RON; saving what was loaded gives the same data.

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

/// A block-diagram model (one RON file).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Diagram {
    #[serde(default)]
    pub name: String,
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    /// Model-level named parameters that block parameters refer to by name.
    #[serde(default, deserialize_with = "unique_keys")]
    pub parameters: IndexMap<String, Parameter>,
    /// Root (or subsystem) inputs.
    #[serde(default)]
    pub inports: Vec<Inport>,
    /// Root (or subsystem) outputs.
    #[serde(default)]
    pub outports: Vec<Outport>,
    #[serde(default, deserialize_with = "unique_keys")]
    pub blocks: IndexMap<String, BlockDef>,
    /// Connections from one output to one or more inputs: `(from: "valve.qa", to: ["cha.q1"])`.
    #[serde(default)]
    pub wires: Vec<Wire>,
    #[serde(default)]
    pub simulation: Simulation,
    /// Editor positions of blocks; the physics ignores it.
    #[serde(default, skip_serializing_if = "IndexMap::is_empty")]
    pub layout: IndexMap<String, (f32, f32)>,
    /// The versions this model came from and their errors (written by `fit` and
    /// `apply`): the error ladder across runs. The physics ignores it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub history: Vec<Version>,
    /// The comment lines at the top of the file, kept so that saving preserves them.
    #[serde(skip)]
    pub header: String,
}

/// One version of a model in its history: what was done, on which data, with what
/// error (mean NRMSE over experiments and channels, as `compare` prints it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Version {
    /// "baseline", "calibrated", "+stribeck_friction on piston" ...
    pub label: String,
    /// The experiments the error was measured on (their names, comma separated).
    pub data: String,
    pub error_percent: f64,
}

/// A named model parameter. `value` is in `unit` (converted to SI when the unit is a
/// known one; other unit strings document an SI value). `bounds` (same unit) declare the
/// parameter uncertain: calibration may move it inside them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Parameter {
    pub value: ParamValue,
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub unit: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bounds: Option<(f64, f64)>,
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub doc: String,
}

impl Parameter {
    pub fn new(value: f64, unit: &str, bounds: Option<(f64, f64)>, doc: &str) -> Self {
        Parameter {
            value: ParamValue::Number(value),
            unit: unit.into(),
            bounds,
            doc: doc.into(),
        }
    }
}

/// A parameter value: a number (SI), an expression or text, or a list of numbers.
/// A list may also hold expressions (`["2*pi*f_c", 1.0]`); it is then kept as the text
/// `"[2*pi*f_c, 1]"`, which list parameters evaluate entry by entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged, try_from = "RawParam")]
pub enum ParamValue {
    Number(f64),
    Text(String),
    List(Vec<f64>),
    Table(Vec<Vec<f64>>),
}

/// What a model file may write as a parameter value.
#[derive(Deserialize)]
#[serde(untagged)]
enum RawParam {
    Number(f64),
    Text(String),
    List(Vec<f64>),
    Table(Vec<Vec<f64>>),
    Expressions(Vec<ListEntry>),
    Other(serde::de::IgnoredAny),
}

#[derive(Deserialize)]
#[serde(untagged)]
enum ListEntry {
    Number(f64),
    Expression(String),
}

impl TryFrom<RawParam> for ParamValue {
    type Error = String;
    fn try_from(raw: RawParam) -> Result<Self, String> {
        Ok(match raw {
            RawParam::Number(v) => ParamValue::Number(v),
            RawParam::Text(t) => ParamValue::Text(t),
            RawParam::List(v) => ParamValue::List(v),
            RawParam::Table(t) => ParamValue::Table(t),
            RawParam::Expressions(entries) => {
                let text: Vec<String> = entries
                    .into_iter()
                    .map(|e| match e {
                        ListEntry::Number(v) => format!("{v}"),
                        ListEntry::Expression(t) => t,
                    })
                    .collect();
                ParamValue::Text(format!("[{}]", text.join(", ")))
            }
            RawParam::Other(_) => {
                return Err(
                    "a parameter is a number, an expression in quotes, a list of \
                     numbers or expressions (like [\"2*pi*f_c\", 1.0]) or a table of numbers"
                        .into(),
                )
            }
        })
    }
}

impl From<f64> for ParamValue {
    fn from(v: f64) -> Self {
        ParamValue::Number(v)
    }
}
impl From<&str> for ParamValue {
    fn from(v: &str) -> Self {
        ParamValue::Text(v.to_string())
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Inport {
    pub name: String,
    pub quantity: crate::units::Quantity,
    /// Value used when no data drives the inport.
    #[serde(default)]
    pub default: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Outport {
    pub name: String,
    /// Source signal, `block.port` (or an inport name).
    pub from: String,
}

/// A block instance. For `kind: "subsystem"`, `file` names another model (relative to
/// this one) or `inline` holds it; `params` then override the subsystem's parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlockDef {
    pub kind: String,
    #[serde(
        default,
        skip_serializing_if = "IndexMap::is_empty",
        deserialize_with = "unique_keys"
    )]
    pub params: IndexMap<String, ParamValue>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inline: Option<Box<Diagram>>,
}

impl BlockDef {
    pub fn new(kind: &str) -> Self {
        BlockDef {
            kind: kind.into(),
            params: IndexMap::new(),
            file: None,
            inline: None,
        }
    }
    pub fn with(mut self, name: &str, value: impl Into<ParamValue>) -> Self {
        self.params.insert(name.into(), value.into());
        self
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wire {
    pub from: String,
    pub to: Vec<String>,
}

impl Wire {
    pub fn new(from: &str, to: &[&str]) -> Self {
        Wire {
            from: from.into(),
            to: to.iter().map(|s| s.to_string()).collect(),
        }
    }
}

/// Simulation settings. Solver names: `stiff` (default, Rosenbrock with error control),
/// `dopri5`, `euler`, `heun`, `rk4`, `bs3`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Simulation {
    pub solver: String,
    pub t_end: f64,
    /// Fixed step (s) of the explicit solvers; maximum step of the variable-step ones.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    pub rtol: f64,
    /// Absolute tolerance relative to each state's typical size.
    pub atol: f64,
    /// Output interval (s) when no data sets the output times.
    pub output_dt: f64,
}

impl Default for Simulation {
    fn default() -> Self {
        Simulation {
            solver: "stiff".into(),
            t_end: 1.0,
            dt: None,
            rtol: 1e-6,
            atol: 1e-6,
            output_dt: 1e-3,
        }
    }
}

impl Simulation {
    /// These settings with a solver, step and relative tolerance given on a command line
    /// or in a call; `None` keeps the setting.
    pub fn overridden(
        &self,
        solver: Option<&str>,
        dt: Option<f64>,
        rtol: Option<f64>,
    ) -> Simulation {
        let mut sim = self.clone();
        if let Some(s) = solver {
            sim.solver = s.to_string();
        }
        if dt.is_some() {
            sim.dt = dt;
        }
        if let Some(r) = rtol {
            sim.rtol = r;
        }
        sim
    }
}

impl Diagram {
    /// Splits `block.port` into its two parts; a bare name is a root inport.
    pub fn split_port(path: &str) -> (&str, Option<&str>) {
        match path.rsplit_once('.') {
            Some((b, p)) => (b, Some(p)),
            None => (path, None),
        }
    }

    /// The names of the root inports, in order.
    pub fn inport_names(&self) -> Vec<String> {
        self.inports.iter().map(|i| i.name.clone()).collect()
    }

    /// The names of the root outports (the compared channels), in order.
    pub fn outport_names(&self) -> Vec<String> {
        self.outports.iter().map(|o| o.name.clone()).collect()
    }

    /// Appends a version, measured on `data`; the first one on that data is preceded by
    /// `before` (the model it started from), so each data set's ladder starts at a
    /// baseline.
    pub fn record_version(&mut self, data: &str, before: (&str, f64), after: (&str, f64)) {
        if !self.history.iter().any(|v| v.data == data) {
            self.history.push(Version {
                label: before.0.to_string(),
                data: data.to_string(),
                error_percent: before.1,
            });
        }
        self.history.push(Version {
            label: after.0.to_string(),
            data: data.to_string(),
            error_percent: after.1,
        });
    }

    /// The history on `data`, as (label, error %) steps.
    pub fn ladder(&self, data: &str) -> Vec<(String, f64)> {
        self.history
            .iter()
            .filter(|v| v.data == data)
            .map(|v| (v.label.clone(), v.error_percent))
            .collect()
    }
}

/// Deserialises a map, refusing a key given twice (a duplicate block name would
/// otherwise silently replace the first block).
fn unique_keys<'de, D, V>(de: D) -> Result<IndexMap<String, V>, D::Error>
where
    D: serde::Deserializer<'de>,
    V: Deserialize<'de>,
{
    struct Visit<V>(std::marker::PhantomData<V>);
    impl<'de, V: Deserialize<'de>> serde::de::Visitor<'de> for Visit<V> {
        type Value = IndexMap<String, V>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a map with unique names")
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(
            self,
            mut map: A,
        ) -> Result<Self::Value, A::Error> {
            let mut out = IndexMap::new();
            while let Some((k, v)) = map.next_entry::<String, V>()? {
                if out.contains_key(&k) {
                    return Err(serde::de::Error::custom(format!("duplicate name '{k}'")));
                }
                out.insert(k, v);
            }
            Ok(out)
        }
    }
    de.deserialize_map(Visit(std::marker::PhantomData))
}

/// Writes SI `values` into the named parameters, in each parameter's own unit.
pub fn set_parameters_si(d: &mut Diagram, values: &std::collections::BTreeMap<String, f64>) {
    for (name, v) in values {
        if let Some(p) = d.parameters.get_mut(name) {
            let factor = if p.unit.is_empty() {
                1.0
            } else {
                crate::units::parse_unit(&p.unit)
                    .map(|u| u.factor)
                    .unwrap_or(1.0)
            };
            p.value = ParamValue::Number(v / factor);
        }
    }
}
