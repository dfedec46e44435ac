//! `modelDescription.xml` for FMI 3.0 and 2.0 co-simulation, written from the variable
//! table; the instantiation token is a name-based UUID of the model text, so the same
//! model always gets the same token and any change to it a new one.

use crate::si::{exponents, BASE_NAMES};
use crate::variables::{Role, Variable, Variables};
use servoscope_engine::Model;
use std::fmt::Write;

/// The FMI version an FMU is written for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FmiVersion {
    V3,
    V2,
}

impl FmiVersion {
    pub fn number(self) -> &'static str {
        match self {
            FmiVersion::V3 => "3.0",
            FmiVersion::V2 => "2.0",
        }
    }
    /// The folder of the Linux x86-64 binary inside the FMU.
    pub fn platform_folder(self) -> &'static str {
        match self {
            FmiVersion::V3 => "x86_64-linux",
            FmiVersion::V2 => "linux64",
        }
    }
}

/// Namespace of the instantiation tokens (a UUID of its own, so that tokens never
/// collide with other name-based UUIDs of the same text).
const TOKEN_NAMESPACE: uuid::Uuid =
    uuid::Uuid::from_u128(0x5e72_05c0_9e3b_4f6a_8d1c_fa11_0fb0_5c0e);

/// The instantiation token (FMI 3) or guid (FMI 2) of an FMU of `model_text`.
pub fn instantiation_token(version: FmiVersion, model_text: &str) -> String {
    let name = format!("servoscope FMI {}\n{model_text}", version.number());
    format!(
        "{{{}}}",
        uuid::Uuid::new_v5(&TOKEN_NAMESPACE, name.as_bytes()).hyphenated()
    )
}

/// A C identifier from a model name (the shared library's file name inside the FMU).
pub fn model_identifier(name: &str) -> String {
    let mut id: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if !id.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
        id.insert(0, '_');
    }
    id
}

/// What a description says besides the variables.
pub struct Header<'a> {
    pub model: &'a Model,
    pub identifier: &'a str,
    pub token: &'a str,
}

pub fn model_description(version: FmiVersion, h: &Header, vars: &Variables) -> String {
    let d = &h.model.diagram;
    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let token_attr = match version {
        FmiVersion::V3 => "instantiationToken",
        FmiVersion::V2 => "guid",
    };
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="{}" modelName="{}" {token_attr}="{}" description="{}" generationTool="Servoscope {}" variableNamingConvention="flat"{}>"#,
        version.number(),
        esc(&d.name),
        h.token,
        esc(&d.description),
        env!("CARGO_PKG_VERSION"),
        if version == FmiVersion::V2 {
            r#" numberOfEventIndicators="0""#
        } else {
            ""
        }
    );
    let _ = writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="{}" canHandleVariableCommunicationStepSize="true" canBeInstantiatedOnlyOncePerProcess="false"/>"#,
        h.identifier
    );
    write_units(&mut x, vars);
    let s = &d.simulation;
    let _ = writeln!(
        x,
        r#"  <DefaultExperiment startTime="0" stopTime="{}" tolerance="{}" stepSize="{}"/>"#,
        num(s.t_end),
        num(s.rtol),
        num(s.output_dt)
    );
    x.push_str("  <ModelVariables>\n");
    for v in &vars.list {
        match version {
            FmiVersion::V3 => write_variable3(&mut x, v),
            FmiVersion::V2 => write_variable2(&mut x, v),
        }
    }
    x.push_str("  </ModelVariables>\n");
    let outputs: Vec<&Variable> = vars
        .list
        .iter()
        .filter(|v| matches!(v.role, Role::Output(_)))
        .collect();
    match version {
        FmiVersion::V3 => {
            x.push_str("  <ModelStructure>\n");
            for v in &outputs {
                let _ = writeln!(x, r#"    <Output valueReference="{}"/>"#, v.value_reference);
            }
            for v in &outputs {
                let _ = writeln!(
                    x,
                    r#"    <InitialUnknown valueReference="{}"/>"#,
                    v.value_reference
                );
            }
            x.push_str("  </ModelStructure>\n");
        }
        FmiVersion::V2 => {
            // Unknowns are named by their 1-based index in ModelVariables.
            let unknowns = |x: &mut String| {
                for v in &outputs {
                    let _ = writeln!(x, r#"      <Unknown index="{}"/>"#, v.value_reference + 1);
                }
            };
            x.push_str("  <ModelStructure>\n    <Outputs>\n");
            unknowns(&mut x);
            x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
            unknowns(&mut x);
            x.push_str("    </InitialUnknowns>\n  </ModelStructure>\n");
        }
    }
    x.push_str("</fmiModelDescription>\n");
    x
}

/// One `Unit` per distinct unit, with its SI base-unit exponents where it has them.
fn write_units(x: &mut String, vars: &Variables) {
    let mut units: Vec<&str> = vars
        .list
        .iter()
        .map(|v| v.unit.as_str())
        .filter(|u| !u.is_empty())
        .collect();
    units.sort_unstable();
    units.dedup();
    x.push_str("  <UnitDefinitions>\n");
    for u in units {
        match exponents(u) {
            Some(e) => {
                let attrs: String = e
                    .iter()
                    .zip(BASE_NAMES)
                    .filter(|(p, _)| **p != 0)
                    .map(|(p, n)| format!(r#" {n}="{p}""#))
                    .collect();
                let _ = writeln!(
                    x,
                    r#"    <Unit name="{}"><BaseUnit{attrs}/></Unit>"#,
                    esc(u)
                );
            }
            None => {
                let _ = writeln!(x, r#"    <Unit name="{}"/>"#, esc(u));
            }
        }
    }
    x.push_str("  </UnitDefinitions>\n");
}

fn causality(v: &Variable) -> (&'static str, &'static str) {
    match v.role {
        Role::Time => ("independent", "continuous"),
        Role::Input(_) => ("input", "continuous"),
        Role::Output(_) => ("output", "continuous"),
        Role::Parameter(_) => ("parameter", "tunable"),
    }
}

/// The unit, start and bounds attributes shared by both versions.
fn value_attributes(v: &Variable) -> String {
    let mut a = String::new();
    if !v.unit.is_empty() {
        let _ = write!(a, r#" unit="{}""#, esc(&v.unit));
    }
    for (name, value) in [("start", v.start), ("min", v.min), ("max", v.max)] {
        if let Some(value) = value {
            let _ = write!(a, r#" {name}="{}""#, num(value));
        }
    }
    a
}

fn write_variable3(x: &mut String, v: &Variable) {
    let (c, var) = causality(v);
    let _ = writeln!(
        x,
        r#"    <Float64 name="{}" valueReference="{}" description="{}" causality="{c}" variability="{var}"{}/>"#,
        esc(&v.name),
        v.value_reference,
        esc(&v.description),
        value_attributes(v)
    );
}

fn write_variable2(x: &mut String, v: &Variable) {
    let (c, var) = causality(v);
    let _ = writeln!(
        x,
        r#"    <ScalarVariable name="{}" valueReference="{}" description="{}" causality="{c}" variability="{var}"><Real{}/></ScalarVariable>"#,
        esc(&v.name),
        v.value_reference,
        esc(&v.description),
        value_attributes(v)
    );
}

/// A number as xs:double (shortest text that reads back the same value).
fn num(v: f64) -> String {
    if v == 0.0 || (1e-3..1e7).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\n' => o.push_str("&#10;"),
            c => o.push(c),
        }
    }
    o
}
