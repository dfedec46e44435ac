//! A model as loaded: its diagram and the source it came from (for error locations and
//! subsystem files).

use crate::compile::{compile, resolve_parameters, Source};
use crate::compiled::Compiled;
use crate::diagram::{set_parameters_si, Diagram};
use crate::error::Result;
use crate::expr::Scope;
use crate::load::{load_diagram, parse_diagram};
use crate::registry::Registry;
use std::path::{Path, PathBuf};

/// A model and where it came from.
#[derive(Clone, Debug)]
pub struct Model {
    pub diagram: Diagram,
    pub source: Source,
}

impl Model {
    pub fn load(path: &Path) -> Result<Model> {
        let diagram = load_diagram(path)?;
        Ok(Model {
            diagram,
            source: Source::file(path),
        })
    }
    /// A model from text (embedded examples, tests); `dir` resolves subsystem files.
    pub fn from_text(text: &str, name: &str) -> Result<Model> {
        let diagram = parse_diagram(text, name)?;
        Ok(Model {
            diagram,
            source: Source {
                path: Some(PathBuf::from(name)),
                text: text.into(),
            },
        })
    }
    pub fn from_diagram(diagram: Diagram) -> Model {
        Model {
            diagram,
            source: Source::default(),
        }
    }
    pub fn compile(&self, registry: &Registry, overrides: &Scope) -> Result<Compiled> {
        compile(&self.diagram, registry, &self.source, overrides)
    }
    /// The model parameters in SI, with overrides applied.
    pub fn parameters(&self, overrides: &Scope) -> Result<Scope> {
        resolve_parameters(&self.diagram, overrides, &self.source)
    }
    /// The model with `overrides` (SI) written into its parameters, so that what starts
    /// from the model's own values (a calibration, a diagnosis) starts there and what is
    /// not fitted keeps them. A name that is no parameter is an error.
    pub fn with_overrides(&self, overrides: &Scope) -> Result<Model> {
        self.parameters(overrides)?;
        let mut diagram = self.diagram.clone();
        set_parameters_si(&mut diagram, overrides);
        Ok(Model {
            diagram,
            source: self.source.clone(),
        })
    }
}
