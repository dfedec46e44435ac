//! Measured data: the CSV mapping dialog (file column -> model name, unit), loading
//! experiments (one CSV, or a suite file of several) through the engine, and the
//! engine's comparison of a run with one.

use servoscope_analysis::experiment::{self, Experiment};
use servoscope_analysis::io::{read_table, ColumnMap, ReadOptions};
use servoscope_analysis::metrics::{compare_trace, ExperimentFit};
use servoscope_engine::Trace;
use std::path::{Path, PathBuf};

/// One file column and what the model calls it.
#[derive(Clone, Debug, PartialEq)]
pub struct MapRow {
    pub column: String,
    /// Model name (inport or outport); empty keeps the column's own name.
    pub name: String,
    /// Unit of the file's values; empty uses the header's (or SI).
    pub unit: String,
}

/// State of the "Load measurement" dialog.
#[derive(Clone, Debug, Default)]
pub struct MeasureDialog {
    pub open: bool,
    pub path: String,
    pub rows: Vec<MapRow>,
    pub error: Option<String>,
}

impl MeasureDialog {
    /// Reads the file's header and proposes a row per column (matching names kept).
    pub fn read_columns(&mut self) {
        self.error = None;
        match read_table(Path::new(self.path.trim()), &ReadOptions::default()) {
            Ok(t) => {
                self.rows = t
                    .columns
                    .keys()
                    .map(|c| MapRow {
                        column: c.clone(),
                        name: c.clone(),
                        unit: t
                            .units
                            .get(c)
                            .and_then(|u| u.as_ref().map(|u| u.symbol.to_string()))
                            .unwrap_or_default(),
                    })
                    .collect();
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }
}

/// The column maps the rows ask for (renamed columns and explicit units only).
pub fn column_maps(rows: &[MapRow]) -> Result<Vec<ColumnMap>, String> {
    rows.iter()
        .filter(|r| !r.name.trim().is_empty())
        .map(|r| {
            let spec = if r.unit.trim().is_empty() {
                format!("{}={}", r.name.trim(), r.column)
            } else {
                format!("{}={}:{}", r.name.trim(), r.column, r.unit.trim())
            };
            spec.parse::<ColumnMap>().map_err(|e| e.to_string())
        })
        .collect()
}

/// A loaded measurement: one experiment.
#[derive(Clone, Debug)]
pub struct Measurement {
    /// The CSV file, or the suite file it came with.
    pub path: PathBuf,
    pub experiment: Experiment,
    /// The error (mean NRMSE) of the latest run on it.
    pub last_error: Option<f64>,
}

/// Loads every experiment of a suite file (RON: files, column maps, parameters).
pub fn load_suite(path: &Path) -> Result<Vec<Measurement>, String> {
    let exps = experiment::load_suite(path).map_err(|e| e.to_string())?;
    Ok(exps
        .into_iter()
        .map(|experiment| Measurement {
            path: path.to_path_buf(),
            experiment,
            last_error: None,
        })
        .collect())
}

/// Loads the CSV with the rows' mapping.
pub fn load(path: &Path, rows: &[MapRow]) -> Result<Measurement, String> {
    let maps = column_maps(rows)?;
    let experiment = Experiment::from_file(path, &maps).map_err(|e| e.to_string())?;
    Ok(Measurement {
        path: path.to_path_buf(),
        experiment,
        last_error: None,
    })
}

/// The engine's channel figures of a run on this measurement's time stamps.
pub fn fit(m: &Measurement, trace: &Trace) -> ExperimentFit {
    compare_trace(&m.experiment, trace, None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dialog_proposes_columns_and_load_maps_units() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bench.csv");
        std::fs::write(&path, "time,pos [mm],p\n0,0,1\n0.1,1,2\n0.2,2,3\n").unwrap();
        let mut dlg = MeasureDialog {
            path: path.display().to_string(),
            ..Default::default()
        };
        dlg.read_columns();
        assert_eq!(dlg.error, None);
        assert_eq!(dlg.rows[0].column, "pos");
        assert_eq!(dlg.rows[0].unit, "mm");
        dlg.rows[0].name = "x".into();
        let m = load(&path, &dlg.rows).unwrap();
        assert_eq!(m.experiment.table.column("x").unwrap()[2], 0.002);
        let bad = MapRow {
            column: "p".into(),
            name: "p".into(),
            unit: "furlong".into(),
        };
        assert!(load(&path, &[bad]).unwrap_err().contains("furlong"));
    }
}
