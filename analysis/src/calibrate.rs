//! Calibrating a model's uncertain parameters on measurements, and the model version
//! that results.

use crate::experiment::{data_key, Experiment};
use crate::fit::{
    fit_global, noise_map, uncertain_params, FitOptions, FitResult, Misfit, Objective,
};
use crate::metrics::Comparison;
use servoscope_engine::diagram::{set_parameters_si, Diagram, Simulation};
use servoscope_engine::error::{Error, Result};
use servoscope_engine::expr::Scope;
use servoscope_engine::model::Model;
use servoscope_engine::registry::Registry;

/// Estimates correlated beyond this (in magnitude) are identifiable only together.
pub const STRONG_CORRELATION: f64 = 0.9;

/// Settings of [`calibrate`].
#[derive(Clone, Debug)]
pub struct CalibrateOptions {
    /// The parameters to fit; empty: every parameter with bounds.
    pub params: Vec<String>,
    pub fit: FitOptions,
}

impl Default for CalibrateOptions {
    fn default() -> Self {
        CalibrateOptions {
            params: Vec::new(),
            fit: FitOptions {
                phase_free: true,
                ..FitOptions::default()
            },
        }
    }
}

/// A calibrated model.
#[derive(Clone, Debug)]
pub struct Calibration {
    pub fit: FitResult,
    /// The model against the data at the start values.
    pub before: Comparison,
    /// The model with the overrides and the fitted values, its version recorded on the
    /// data when the fitted model could be compared.
    pub diagram: Diagram,
}

impl Calibration {
    /// The pairs of fitted parameters whose estimates are strongly correlated, with
    /// their correlation.
    pub fn correlated(&self) -> Vec<(&str, &str, f64)> {
        let (p, r) = (&self.fit.params, &self.fit.correlation);
        (0..p.len())
            .flat_map(|i| (i + 1..p.len()).map(move |j| (i, j)))
            .filter(|&(i, j)| r[i][j].abs() > STRONG_CORRELATION)
            .map(|(i, j)| (p[i].name.as_str(), p[j].name.as_str(), r[i][j]))
            .collect()
    }
}

/// Fits the uncertain parameters of `model` with `overrides` (SI) on `exps`, from the
/// model's values. `progress` receives each iteration and its chi-square.
pub fn calibrate(
    model: &Model,
    registry: &Registry,
    exps: &[Experiment],
    sim: &Simulation,
    overrides: &Scope,
    options: &CalibrateOptions,
    progress: &(dyn Fn(usize, f64) + Sync),
) -> Result<Calibration> {
    let names = (!options.params.is_empty()).then_some(options.params.as_slice());
    let params = uncertain_params(model, names)?;
    if params.is_empty() {
        let name = model
            .source
            .path
            .as_ref()
            .map_or("the model".into(), |p| p.display().to_string());
        return Err(Error::Usage(format!(
            "{name}: no parameter has bounds; nothing to fit"
        )));
    }
    let scope = model.parameters(overrides)?;
    let start: Vec<f64> = params.iter().map(|p| scope[&p.name]).collect();
    let obj = Objective {
        model,
        registry,
        base: overrides.clone(),
        exps,
        sim,
        noise: noise_map(exps, &model.diagram.outport_names()),
        misfit: Misfit::Time,
    };
    let before = obj.comparison(&params, &start)?;
    let fit = fit_global(&obj, &params, &start, &options.fit, progress)?;
    let mut diagram = model.diagram.clone();
    if let Some(after) = &fit.after {
        diagram.record_version(
            &data_key(exps),
            ("baseline", 100.0 * before.error),
            ("calibrated", 100.0 * after.error),
        );
    }
    let mut values = overrides.clone();
    values.extend(fit.scope());
    set_parameters_si(&mut diagram, &values);
    Ok(Calibration {
        fit,
        before,
        diagram,
    })
}
