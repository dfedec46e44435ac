//! The effect catalog and the built-in example: the reference actuator and the
//! measurements of the demo's rig, which has an effect the model lacks.

use crate::data::PyExperiment;
use crate::errors::OrPyErr;
use crate::model::PyModel;
use crate::progress::interruptible;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use servoscope_analysis::synth::{
    demo_truth, reference_measurements, DDV_MODEL, DEMO_HIDDEN_EFFECT, REFERENCE_EXPERIMENTS,
};
use servoscope_blocks::effects::{catalog, find_effect};
use servoscope_engine::{Error, Model};
use servoscope_fmu::import::full_registry;

/// The effect catalog: id, the block kinds it attaches to, its parameters (name,
/// lower and upper bound, unit), what it does and the symptom it explains.
#[pyfunction]
pub fn effects(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    catalog()
        .iter()
        .map(|e| {
            let d = PyDict::new(py);
            d.set_item("id", e.id)?;
            d.set_item("attaches_to", e.attaches_to.to_vec())?;
            let params: Vec<(&str, f64, f64, &str)> = e
                .params
                .iter()
                .map(|p| (p.name, p.lo, p.hi, p.unit))
                .collect();
            d.set_item("params", params)?;
            d.set_item("summary", e.summary)?;
            d.set_item("symptom", e.symptom)?;
            Ok(d)
        })
        .collect()
}

/// The reference DDV actuator model (models/ddv_actuator.ron), built in.
#[pyfunction]
pub fn reference_model() -> PyResult<PyModel> {
    Ok(PyModel {
        inner: Model::from_text(DDV_MODEL, "ddv_actuator.ron").or_py()?,
    })
}

/// Measurements of the demo's rig (the reference actuator with a hidden effect): the
/// reference experiments `names` (all six by default), seeded as `servoscope demo`.
#[pyfunction]
#[pyo3(signature = (names=None))]
pub fn demo_rig(py: Python<'_>, names: Option<Vec<String>>) -> PyResult<Vec<PyExperiment>> {
    let names: Vec<String> = names.unwrap_or_else(|| {
        REFERENCE_EXPERIMENTS
            .iter()
            .map(|s| s.to_string())
            .collect()
    });
    let exps = interruptible(py, || {
        let model = Model::from_text(DDV_MODEL, "ddv_actuator.ron")?;
        let hidden = find_effect(DEMO_HIDDEN_EFFECT).map_err(Error::Usage)?;
        let truth = demo_truth(&model, &hidden)?;
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        reference_measurements(&truth, &full_registry(), &names, &model.diagram.simulation)
    })?;
    Ok(exps
        .into_iter()
        .map(|inner| PyExperiment { inner })
        .collect())
}
