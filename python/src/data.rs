//! Measurements: `Experiment`, built from numpy arrays, read from a CSV file or from a
//! suite file, and handed back as numpy arrays.

use crate::errors::{DataError, OrPyErr};
use indexmap::IndexMap;
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use servoscope_analysis::experiment::load_suite;
use servoscope_analysis::io::{ColumnMap, Table};
use servoscope_analysis::Experiment;
use std::collections::HashMap;
use std::path::PathBuf;

/// One measured run: time, columns in SI and the parameter values that belong to it.
#[pyclass(name = "Experiment", module = "servoscope._native", frozen)]
#[derive(Clone)]
pub struct PyExperiment {
    pub inner: Experiment,
}

#[pymethods]
impl PyExperiment {
    /// An experiment named `name` from a time array (s, strictly increasing) and columns
    /// (SI, one value per time), with its own parameter values `params` (SI).
    #[staticmethod]
    #[pyo3(signature = (name, time, columns, params=None))]
    fn from_arrays(
        name: &str,
        time: PyReadonlyArray1<'_, f64>,
        columns: Vec<(String, PyReadonlyArray1<'_, f64>)>,
        params: Option<HashMap<String, f64>>,
    ) -> PyResult<Self> {
        let time = contiguous(&time, name, "time")?.to_vec();
        let mut cols = IndexMap::new();
        for (column, values) in &columns {
            cols.insert(column.clone(), contiguous(values, name, column)?.to_vec());
        }
        let table = Table::from_si(name, time, cols);
        check_table(&table)?;
        Ok(PyExperiment {
            inner: Experiment {
                overrides: params.unwrap_or_default().into_iter().collect(),
                ..Experiment::new(name, table)
            },
        })
    }

    /// An experiment read from a CSV file (the CLI's `--data`); `maps` bind model names
    /// to differently named columns: `"x=EXP_PosFb:mm"` (the CLI's `--map`).
    #[staticmethod]
    #[pyo3(signature = (path, maps=Vec::new()))]
    fn from_csv(path: PathBuf, maps: Vec<String>) -> PyResult<Self> {
        let maps = maps
            .iter()
            .map(|m| m.parse::<ColumnMap>())
            .collect::<Result<Vec<_>, _>>()
            .or_py()?;
        let inner = Experiment::from_file(&path, &maps).or_py()?;
        Ok(PyExperiment { inner })
    }

    /// Every experiment of a suite file (RON), with its maps and parameter values.
    #[staticmethod]
    fn read_suite(path: PathBuf) -> PyResult<Vec<Self>> {
        let exps = load_suite(&path).or_py()?;
        Ok(exps
            .into_iter()
            .map(|inner| PyExperiment { inner })
            .collect())
    }

    /// The experiment's name (a CSV file's stem).
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// The parameter values (SI) that belong to this experiment.
    #[getter]
    fn params(&self) -> HashMap<String, f64> {
        self.inner
            .overrides
            .iter()
            .map(|(k, v)| (k.clone(), *v))
            .collect()
    }

    /// The time stamps (s).
    fn time<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.table.time)
    }

    /// The columns (SI) by name, in file order.
    fn columns<'py>(&self, py: Python<'py>) -> Vec<(String, Bound<'py, PyArray1<f64>>)> {
        self.inner
            .table
            .columns
            .iter()
            .map(|(k, v)| (k.clone(), PyArray1::from_slice(py, v)))
            .collect()
    }

    /// The unit each column had in its file (`None`: none given, SI assumed).
    fn units(&self) -> Vec<(String, Option<String>)> {
        self.inner
            .table
            .units
            .iter()
            .map(|(k, u)| (k.clone(), u.as_ref().map(|u| u.symbol.to_string())))
            .collect()
    }

    fn __repr__(&self) -> String {
        let t = &self.inner.table;
        format!(
            "Experiment('{}', {} samples, columns: {})",
            self.inner.name,
            t.len(),
            t.header[1..].join(", ")
        )
    }
}

/// The values of an array without a copy of a strided one going unnoticed.
fn contiguous<'a>(
    values: &'a PyReadonlyArray1<'_, f64>,
    source: &str,
    column: &str,
) -> PyResult<&'a [f64]> {
    values.as_slice().map_err(|_| {
        DataError::new_err(format!(
            "{source}: column '{column}' is not a contiguous float64 array"
        ))
    })
}

/// What a CSV file must satisfy, for arrays too: at least two rows, time strictly
/// increasing, every value finite, every column as long as the time.
fn check_table(table: &Table) -> PyResult<()> {
    let source = &table.source;
    let time = &table.time;
    if time.len() < 2 {
        return Err(DataError::new_err(format!(
            "{source}: needs at least two rows of data"
        )));
    }
    if let Some(i) = time.iter().position(|t| !t.is_finite()) {
        return Err(DataError::new_err(format!(
            "{source}: row {i}: time {} is not finite",
            time[i]
        )));
    }
    if let Some(i) = (1..time.len()).find(|&i| time[i] <= time[i - 1]) {
        return Err(DataError::new_err(format!(
            "{source}: row {i}: time {} s is not after the previous {} s",
            time[i],
            time[i - 1]
        )));
    }
    for (name, values) in &table.columns {
        if values.len() != time.len() {
            return Err(DataError::new_err(format!(
                "{source}: column '{name}' has {} values for {} time points",
                values.len(),
                time.len()
            )));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(DataError::new_err(format!(
                "{source}: row {i}, column '{name}': {} is not finite",
                values[i]
            )));
        }
    }
    Ok(())
}
