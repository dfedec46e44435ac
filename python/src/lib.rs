//! The native module of the `servoscope` Python package: models, experiments,
//! diagnoses, the effect catalog, the built-in demo rig and the exceptions. The Python
//! layer (`servoscope/__init__.py`) turns the numpy results into pandas tables.

mod data;
mod diagnose;
mod errors;
mod model;
mod progress;
mod rig;
mod settings;

use pyo3::prelude::*;

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<data::PyExperiment>()?;
    m.add_class::<diagnose::PyDiagnosis>()?;
    m.add_function(wrap_pyfunction!(model::load, m)?)?;
    m.add_function(wrap_pyfunction!(rig::effects, m)?)?;
    m.add_function(wrap_pyfunction!(rig::reference_model, m)?)?;
    m.add_function(wrap_pyfunction!(rig::demo_rig, m)?)?;
    Ok(())
}
