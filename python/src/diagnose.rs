//! `Diagnosis`: the outcome of a diagnosis, its error ladder, the improved model it
//! proposes and its report.

use crate::errors::OrPyErr;
use crate::model::{model_label, require_data, to_json, PyModel};
use crate::progress::{interruptible, StatusLines};
use pyo3::prelude::*;
use servoscope_analysis::apply::{calibrated_version, candidate_version};
use servoscope_analysis::experiment::{check_inputs, data_key};
use servoscope_analysis::regions::RegionPolicy;
use servoscope_analysis::report::{diagnosis_report, write_report};
use servoscope_analysis::{diagnose, DiagnoseOptions, Diagnosis, Experiment};
use servoscope_blocks::effects::catalog;
use servoscope_engine::diagram::Simulation;
use servoscope_engine::Model;
use servoscope_fmu::import::full_registry;
use std::path::PathBuf;

/// Which catalogued effect a model misses, if any, on a set of experiments.
#[pyclass(name = "Diagnosis", module = "servoscope._native", frozen)]
pub struct PyDiagnosis {
    diagnosis: Diagnosis,
    /// The diagnosed model (with the overrides written into it).
    model: Model,
    experiments: Vec<Experiment>,
}

impl PyDiagnosis {
    /// Runs the diagnosis with the GIL released.
    pub fn run(
        py: Python<'_>,
        model: Model,
        experiments: Vec<Experiment>,
        sim: &Simulation,
        only: Vec<String>,
        status: &StatusLines,
    ) -> PyResult<Self> {
        let opts = DiagnoseOptions {
            only,
            ..DiagnoseOptions::default()
        };
        let diagnosis = interruptible(py, || {
            require_data(&experiments, "diagnose")?;
            check_inputs(&model, &experiments)?;
            diagnose(
                &model,
                &full_registry(),
                &catalog(),
                &experiments,
                sim,
                &opts,
                &|m: &str| status.line(m),
            )
        })?;
        Ok(PyDiagnosis {
            diagnosis,
            model,
            experiments,
        })
    }

    /// The model's earlier versions on these experiments, from its history.
    fn history(&self) -> Vec<(String, f64)> {
        self.model.diagram.ladder(&data_key(&self.experiments))
    }
}

#[pymethods]
impl PyDiagnosis {
    /// The id of the missing effect, or "none".
    #[getter]
    fn verdict(&self) -> String {
        self.diagnosis.verdict.clone()
    }

    /// The block the verdict's effect goes on, or None.
    #[getter]
    fn block(&self) -> Option<String> {
        self.diagnosis.best().map(|c| c.block.clone())
    }

    /// The verdict in words.
    #[getter]
    fn summary(&self) -> String {
        self.diagnosis.summary.clone()
    }

    /// Everything the diagnosis found (stages, candidates, tests) as JSON text.
    fn to_json(&self) -> PyResult<String> {
        to_json(&self.diagnosis)
    }

    /// The error ladder as (label, mean NRMSE %) steps: the model's earlier versions
    /// on these experiments or its baseline, the calibrated model, the verdict.
    fn ladder(&self) -> Vec<(String, f64)> {
        self.diagnosis.ladder(&self.history())
    }

    /// The improved model: the verdict's effect added with its fitted values, or the
    /// calibrated model when nothing is missing; its version is recorded in its history.
    fn apply(&self) -> PyModel {
        let data = data_key(&self.experiments);
        let diagram = match self.diagnosis.best() {
            Some(best) => candidate_version(&self.diagnosis, best, &data),
            None => calibrated_version(&self.diagnosis, &data),
        };
        PyModel {
            inner: Model {
                diagram,
                source: self.model.source.clone(),
            },
        }
    }

    /// Writes the diagnosis report (HTML) into the folder `path`, as `servoscope
    /// diagnose --report`; returns the path of its index.html.
    #[pyo3(signature = (path, title=None))]
    fn report(&self, py: Python<'_>, path: PathBuf, title: Option<String>) -> PyResult<PathBuf> {
        let title = title.unwrap_or_else(|| format!("Diagnosis of {}", model_label(&self.model)));
        py.allow_threads(|| {
            let report = diagnosis_report(
                &title,
                &self.diagnosis,
                &self.experiments,
                &self.model.diagram.inport_names(),
                &self.history(),
                &RegionPolicy::default(),
            );
            write_report(&path, &report)
        })
        .or_py()
    }

    fn __repr__(&self) -> String {
        format!("Diagnosis(verdict='{}')", self.diagnosis.verdict)
    }
}
