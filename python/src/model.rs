//! `Model`: a loaded model, its parameters and ports, and the library calls on it (run,
//! compare, fit, save, report). Long calls release the GIL.

use crate::data::PyExperiment;
use crate::diagnose::PyDiagnosis;
use crate::errors::{OrPyErr, UsageError};
use crate::progress::{interruptible, SimProgress, StatusLines};
use crate::settings::{si_values, ParamArg, SimOptions};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use servoscope_analysis::calibrate::{calibrate, CalibrateOptions};
use servoscope_analysis::experiment::{check_inputs, run_model};
use servoscope_analysis::regions::{comparison_regions, RegionPolicy};
use servoscope_analysis::report::{bode_plots, comparison_report, write_report};
use servoscope_analysis::{compare, Experiment};
use servoscope_engine::atomic_file::same_file;
use servoscope_engine::diagram::ParamValue;
use servoscope_engine::expr::Scope;
use servoscope_engine::{Error, Model};
use servoscope_fmu::import::full_registry;
use std::collections::HashMap;
use std::path::PathBuf;

/// A model as loaded: its diagram and the file it came from.
#[pyclass(name = "Model", module = "servoscope._native")]
#[derive(Clone)]
pub struct PyModel {
    pub inner: Model,
}

/// Loads a model file (RON).
#[pyfunction]
pub fn load(path: PathBuf) -> PyResult<PyModel> {
    Ok(PyModel {
        inner: Model::load(&path).or_py()?,
    })
}

/// The CLI's output table of a simulation: time and one named column per channel.
type Columns<'py> = (
    Bound<'py, PyArray1<f64>>,
    Vec<(String, String, Bound<'py, PyArray1<f64>>)>,
);

#[pymethods]
impl PyModel {
    /// The model read from RON text; `name` stands for the file in messages.
    #[staticmethod]
    #[pyo3(signature = (text, name="model.ron"))]
    fn from_text(text: &str, name: &str) -> PyResult<Self> {
        Ok(PyModel {
            inner: Model::from_text(text, name).or_py()?,
        })
    }

    /// The file the model was loaded from, if any.
    #[getter]
    fn path(&self) -> Option<PathBuf> {
        self.inner.source.path.clone()
    }

    /// The model's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.diagram.name.clone()
    }

    /// The model parameters: name, value as written, unit, bounds, doc and the value in SI.
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let si = self.inner.parameters(&Scope::new()).or_py()?;
        self.inner
            .diagram
            .parameters
            .iter()
            .map(|(name, p)| {
                let d = PyDict::new(py);
                d.set_item("name", name)?;
                match &p.value {
                    ParamValue::Number(v) => d.set_item("value", v)?,
                    ParamValue::Text(t) => d.set_item("value", t)?,
                    ParamValue::List(v) => d.set_item("value", v)?,
                    ParamValue::Table(v) => d.set_item("value", v)?,
                }
                d.set_item("unit", &p.unit)?;
                d.set_item("bounds", p.bounds)?;
                d.set_item("doc", &p.doc)?;
                d.set_item("si", si.get(name))?;
                Ok(d)
            })
            .collect()
    }

    /// The model with these parameter values (SI numbers or expressions with units,
    /// like `"1000 psi"`) written into it. A name that is no parameter is an error.
    fn with_parameters(&self, values: HashMap<String, ParamArg>) -> PyResult<Self> {
        let scope = si_values(&values)?;
        Ok(PyModel {
            inner: self.inner.with_overrides(&scope).or_py()?,
        })
    }

    /// The root inports: name, quantity, SI unit and default value.
    fn inports(&self) -> Vec<(String, String, String, f64)> {
        self.inner
            .diagram
            .inports
            .iter()
            .map(|i| {
                let q = i.quantity;
                (
                    i.name.clone(),
                    q.name().into(),
                    q.si_unit().into(),
                    i.default,
                )
            })
            .collect()
    }

    /// The root outports: name, quantity and SI unit.
    fn outports(&self) -> PyResult<Vec<(String, String, String)>> {
        let compiled = self
            .inner
            .compile(&full_registry(), &Scope::new())
            .or_py()?;
        Ok(compiled
            .outputs()
            .iter()
            .map(|o| {
                let q = o.quantity;
                (o.name.clone(), q.name().into(), q.si_unit().into())
            })
            .collect())
    }

    /// Compiles the model as `servoscope check` does: returns the number of blocks
    /// (after flattening subsystems) and of states; raises `ModelError` otherwise.
    fn check<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let compiled = self
            .inner
            .compile(&full_registry(), &Scope::new())
            .or_py()?;
        let d = PyDict::new(py);
        d.set_item("blocks", compiled.blocks().len())?;
        d.set_item("states", compiled.n_states())?;
        Ok(d)
    }

    /// Simulates as `servoscope run` does: over `data` (an Experiment) at its time
    /// stamps, or from 0 to `t_end` without data. Returns the time, the recorded channels
    /// (name, SI unit, values) as numpy arrays, and the warnings about inports the data
    /// leave undriven. `progress(fraction)` is called now and then; Ctrl-C stops the run.
    #[pyo3(signature = (options, data=None, t_end=None, probes=Vec::new(), progress=None))]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        options: SimOptions,
        data: Option<PyRef<'_, PyExperiment>>,
        t_end: Option<f64>,
        probes: Vec<String>,
        progress: Option<PyObject>,
    ) -> PyResult<(Columns<'py>, Vec<String>)> {
        let exp = data.as_ref().map(|e| &e.inner);
        let undriven = match exp {
            Some(e) => check_inputs(&self.inner, std::slice::from_ref(e)).or_py()?,
            None => Vec::new(),
        };
        let overrides = options.overrides()?;
        let sim = options.simulation(&self.inner);
        let mut watch = SimProgress::new(progress);
        let model = &self.inner;
        let result = py.allow_threads(|| {
            run_model(
                model,
                &full_registry(),
                &overrides,
                exp,
                &sim,
                None,
                t_end,
                &probes,
                &mut |f| watch.report(f),
            )
        });
        let trace = watch.finish(result.or_py())?;
        let channels = trace
            .names
            .into_iter()
            .zip(trace.quantities)
            .zip(trace.values)
            .map(|((name, q), v)| (name, q.si_unit().to_string(), PyArray1::from_vec(py, v)))
            .collect();
        let warnings = undriven.iter().map(|u| u.to_string()).collect();
        Ok(((PyArray1::from_vec(py, trace.time), channels), warnings))
    }

    /// Compares the model with the experiments as `servoscope compare` does. Returns the
    /// comparison and the failure regions, each as JSON text.
    fn compare(
        &self,
        py: Python<'_>,
        experiments: Vec<PyExperiment>,
        options: SimOptions,
    ) -> PyResult<(String, String)> {
        let exps = inner_experiments(experiments);
        let overrides = options.overrides()?;
        let sim = options.simulation(&self.inner);
        let model = &self.inner;
        let (cmp, regions) = interruptible(py, || {
            require_data(&exps, "compare")?;
            check_inputs(model, &exps)?;
            let cmp = compare(model, &full_registry(), &overrides, &exps, &sim)?;
            let inports = model.diagram.inport_names();
            let regions = comparison_regions(&cmp, &exps, &inports, &RegionPolicy::default());
            Ok((cmp, regions))
        })?;
        Ok((to_json(&cmp)?, to_json(&regions)?))
    }

    /// Calibrates the uncertain parameters (all with bounds, or `params`) on the
    /// experiments as `servoscope fit` does. Returns the fitted model, the fit (JSON),
    /// the comparisons before and after (JSON) and the strongly correlated pairs.
    /// `progress(line)` receives a line per iteration. `starts` > 1 fits from the model's
    /// values and starts drawn over the bounds (stream k of `seed`) and keeps the best.
    #[pyo3(signature = (experiments, options, params=None, progress=None, starts=1, seed=1))]
    #[allow(clippy::type_complexity, clippy::too_many_arguments)]
    fn fit(
        &self,
        py: Python<'_>,
        experiments: Vec<PyExperiment>,
        options: SimOptions,
        params: Option<Vec<String>>,
        progress: Option<PyObject>,
        starts: usize,
        seed: u64,
    ) -> PyResult<(PyModel, String, String, String, Vec<(String, String, f64)>)> {
        let exps = inner_experiments(experiments);
        let overrides = options.overrides()?;
        let sim = options.simulation(&self.inner);
        let status = StatusLines::new(progress);
        let opts = CalibrateOptions {
            params: params.unwrap_or_default(),
            starts,
            seed,
            ..CalibrateOptions::default()
        };
        let model = &self.inner;
        let cal = interruptible(py, || {
            require_data(&exps, "fit")?;
            check_inputs(model, &exps)?;
            let progress = |it: usize, chi2: f64| {
                status.line(&format!("fitting: iteration {it}, chi2 {chi2:.4e}"))
            };
            calibrate(
                model,
                &full_registry(),
                &exps,
                &sim,
                &overrides,
                &opts,
                &progress,
            )
        })?;
        let correlated = cal
            .correlated()
            .into_iter()
            .map(|(p, q, r)| (p.to_string(), q.to_string(), r))
            .collect();
        let fitted = PyModel {
            inner: Model {
                diagram: cal.diagram.clone(),
                source: self.inner.source.clone(),
            },
        };
        Ok((
            fitted,
            to_json(&cal.fit)?,
            to_json(&cal.before)?,
            to_json(&cal.fit.after)?,
            correlated,
        ))
    }

    /// Diagnoses which catalogued effect the model misses as `servoscope diagnose`
    /// does, among the effects `only` when given. `progress(line)` receives status lines.
    #[pyo3(signature = (experiments, options, only=None, progress=None))]
    fn diagnose(
        &self,
        py: Python<'_>,
        experiments: Vec<PyExperiment>,
        options: SimOptions,
        only: Option<Vec<String>>,
        progress: Option<PyObject>,
    ) -> PyResult<PyDiagnosis> {
        let only = only.unwrap_or_default();
        for id in &only {
            servoscope_blocks::effects::find_effect(id).map_err(UsageError::new_err)?;
        }
        let model = self.inner.with_overrides(&options.overrides()?).or_py()?;
        let exps = inner_experiments(experiments);
        let sim = options.simulation(&model);
        let status = StatusLines::new(progress);
        PyDiagnosis::run(py, model, exps, &sim, only, &status)
    }

    /// Saves the model (RON) atomically. Refuses to write over the file it was loaded
    /// from unless `overwrite` is true.
    #[pyo3(signature = (path, overwrite=false))]
    fn save(&self, path: PathBuf, overwrite: bool) -> PyResult<()> {
        if let Some(source) = &self.inner.source.path {
            if !overwrite && same_file(source, &path) {
                return Err(UsageError::new_err(format!(
                    "{}: refusing to overwrite the input model; choose another path or pass overwrite=True",
                    path.display()
                )));
            }
        }
        servoscope_engine::load::save_diagram(&self.inner.diagram, &path).or_py()
    }

    /// The model as RON text, as `save` writes it.
    fn to_ron(&self) -> PyResult<String> {
        servoscope_engine::load::to_ron(&self.inner.diagram).or_py()
    }

    /// Writes the HTML report of the model against the experiments into the folder
    /// `path` (as `servoscope compare --report`); returns the path of its index.html.
    #[pyo3(signature = (experiments, path, options, title=None))]
    fn report(
        &self,
        py: Python<'_>,
        experiments: Vec<PyExperiment>,
        path: PathBuf,
        options: SimOptions,
        title: Option<String>,
    ) -> PyResult<PathBuf> {
        let exps = inner_experiments(experiments);
        let overrides = options.overrides()?;
        let sim = options.simulation(&self.inner);
        let model = &self.inner;
        let title =
            title.unwrap_or_else(|| format!("{}: model against measurements", model_label(model)));
        interruptible(py, || {
            require_data(&exps, "report")?;
            check_inputs(model, &exps)?;
            let cmp = compare(model, &full_registry(), &overrides, &exps, &sim)?;
            let inports = model.diagram.inport_names();
            let regions = comparison_regions(&cmp, &exps, &inports, &RegionPolicy::default());
            let frfs = bode_plots(&cmp, &exps, &inports, &Default::default());
            write_report(&path, &comparison_report(&title, &cmp, regions, frfs))
        })
    }

    fn __repr__(&self) -> String {
        format!("Model('{}')", model_label(&self.inner))
    }
}

/// The file a model came from, or its name.
pub fn model_label(model: &Model) -> String {
    match &model.source.path {
        Some(p) => p.display().to_string(),
        None => model.diagram.name.clone(),
    }
}

pub fn inner_experiments(exps: Vec<PyExperiment>) -> Vec<Experiment> {
    exps.into_iter().map(|e| e.inner).collect()
}

/// Calls that compare need at least one experiment.
pub fn require_data(exps: &[Experiment], call: &str) -> Result<(), Error> {
    if exps.is_empty() {
        return Err(Error::Usage(format!(
            "{call} needs measurements: one or more experiments"
        )));
    }
    Ok(())
}

/// Any serialisable result as JSON text, for the Python layer to read.
pub fn to_json<T: serde::Serialize>(value: &T) -> PyResult<String> {
    serde_json::to_string(value).map_err(|e| UsageError::new_err(format!("cannot convert: {e}")))
}
