//! Calibrating a model's uncertain parameters on measurements, and the model version
//! that results.

use crate::experiment::{data_key, Experiment};
use crate::fit::{
    fit_global, noise_map, uncertain_params, FitOptions, FitParam, FitResult, Misfit, Objective,
};
use crate::inputs::Inputs;
use crate::io::{read_json, write_json, Real};
use crate::metrics::Comparison;
use crate::shard::assemble;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Uniform};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use servoscope_engine::diagram::{set_parameters_si, Diagram, Simulation};
use servoscope_engine::error::{Error, Result};
use servoscope_engine::expr::Scope;
use servoscope_engine::model::Model;
use servoscope_engine::registry::Registry;
use std::ops::Range;
use std::path::Path;

/// Estimates correlated beyond this (in magnitude) are identifiable only together.
pub const STRONG_CORRELATION: f64 = 0.9;

/// Settings of [`calibrate`].
#[derive(Clone, Debug)]
pub struct CalibrateOptions {
    /// The parameters to fit; empty: every parameter with bounds.
    pub params: Vec<String>,
    pub fit: FitOptions,
    /// Number of starts: the model's values, then `starts - 1` drawn over the bounds.
    pub starts: usize,
    /// Seed of the drawn starts (start k draws from stream k).
    pub seed: u64,
}

impl Default for CalibrateOptions {
    fn default() -> Self {
        CalibrateOptions {
            params: Vec::new(),
            fit: FitOptions {
                phase_free: true,
                ..FitOptions::default()
            },
            starts: 1,
            seed: 1,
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
    /// The start the fit came from (0: the model's values).
    pub start: usize,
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
/// model's values and the other starts of `options`; the best fit wins. `progress`
/// receives each iteration and its chi-square.
pub fn calibrate(
    model: &Model,
    registry: &Registry,
    exps: &[Experiment],
    sim: &Simulation,
    overrides: &Scope,
    options: &CalibrateOptions,
    progress: &(dyn Fn(usize, f64) + Sync),
) -> Result<Calibration> {
    let c = Calibrator::new(model, registry, exps, sim, overrides, options)?;
    let fits = c.fit_starts(0..c.starts.len(), progress);
    let best = lowest_chi2(
        fits.iter()
            .map(|(k, f)| (*k, f.as_ref().map(|f| f.chi2_after))),
    );
    let fit = fits
        .into_iter()
        .find(|(k, _)| Some(*k) == best)
        .and_then(|(k, f)| Some((k, f?)));
    match fit {
        Some((k, fit)) => c.finish(k, fit),
        // Every start failed: the model's own start reports why.
        None => c.finish(0, c.fit_start(0, progress)?),
    }
}

/// The start with the lowest final chi-square (the first on a tie), of the fits that
/// succeeded.
pub fn lowest_chi2(fits: impl Iterator<Item = (usize, Option<f64>)>) -> Option<usize> {
    fits.filter_map(|(k, chi2)| Some((k, chi2?)))
        .filter(|(_, chi2)| !chi2.is_nan())
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
        .map(|(k, _)| k)
}

/// A calibration in stages, for a fan-out of its starts: [`Calibrator::fit_starts`] of
/// any slice of them, then [`Calibrator::finish`] of the best. A fit depends on its
/// start alone, so a sharded calibration is the unsharded one.
pub struct Calibrator<'a> {
    obj: Objective<'a>,
    params: Vec<FitParam>,
    /// The starts: the model's values first.
    pub starts: Vec<Vec<f64>>,
    options: &'a CalibrateOptions,
    overrides: &'a Scope,
}

impl<'a> Calibrator<'a> {
    pub fn new(
        model: &'a Model,
        registry: &'a Registry,
        exps: &'a [Experiment],
        sim: &'a Simulation,
        overrides: &'a Scope,
        options: &'a CalibrateOptions,
    ) -> Result<Self> {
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
        if options.starts == 0 {
            return Err(Error::Usage(
                "a calibration needs at least one start".into(),
            ));
        }
        let scope = model.parameters(overrides)?;
        let own: Vec<f64> = params.iter().map(|p| scope[&p.name]).collect();
        let starts = drawn_starts(&params, own, options.starts, options.seed);
        Ok(Calibrator {
            obj: Objective {
                model,
                registry,
                base: overrides.clone(),
                exps,
                sim,
                noise: noise_map(exps, &model.diagram.outport_names()),
                misfit: Misfit::Time,
            },
            params,
            starts,
            options,
            overrides,
        })
    }

    /// The fits from starts `which`, each with its index (none where it failed).
    pub fn fit_starts(
        &self,
        which: Range<usize>,
        progress: &(dyn Fn(usize, f64) + Sync),
    ) -> Vec<(usize, Option<FitResult>)> {
        which
            .into_par_iter()
            .map(|k| (k, self.fit_start(k, progress).ok()))
            .collect()
    }

    /// The fit from start `k`.
    pub fn fit_start(&self, k: usize, progress: &(dyn Fn(usize, f64) + Sync)) -> Result<FitResult> {
        let start = self
            .starts
            .get(k)
            .ok_or_else(|| Error::Usage(format!("the calibration has no start {k}")))?;
        fit_global(&self.obj, &self.params, start, &self.options.fit, progress)
    }

    /// The calibrated model of a fit, its version recorded against the model's values.
    ///
    /// `fit` came from start `start`; the result's `initial` and `chi2_before` are those of
    /// the model's values, whichever start won.
    pub fn finish(&self, start: usize, mut fit: FitResult) -> Result<Calibration> {
        let before = self.obj.comparison(&self.params, &self.starts[0])?;
        if start != 0 {
            fit.initial = self.starts[0].clone();
            fit.chi2_before = before.chi2;
        }
        let mut diagram = self.obj.model.diagram.clone();
        if let Some(after) = &fit.after {
            diagram.record_version(
                &data_key(self.obj.exps),
                ("baseline", 100.0 * before.error),
                ("calibrated", 100.0 * after.error),
            );
        }
        let mut values = self.overrides.clone();
        values.extend(fit.scope());
        set_parameters_si(&mut diagram, &values);
        Ok(Calibration {
            fit,
            before,
            diagram,
            start,
        })
    }
}

/// `own`, then `count - 1` starts with each parameter uniform over its bounds (in its
/// fit coordinate: logarithmic for a range of decades), start k from stream k of `seed`.
fn drawn_starts(params: &[FitParam], own: Vec<f64>, count: usize, seed: u64) -> Vec<Vec<f64>> {
    let unit = Uniform::new_inclusive(0.0, 1.0).expect("0 <= 1");
    let drawn = (1..count).map(|k| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(k as u64);
        params
            .iter()
            .map(|p| p.value(unit.sample(&mut rng)))
            .collect()
    });
    std::iter::once(own).chain(drawn).collect()
}

/// A planned multi-start calibration: what to read, which parameters, and the starts.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationPlan {
    pub inputs: Inputs,
    /// The parameters to fit; empty: every parameter with bounds.
    #[serde(default)]
    pub params: Vec<String>,
    pub starts: usize,
    pub seed: u64,
}

/// The final chi-squares of one shard's starts (none where the fit failed).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartsPart {
    /// The plan's starts and seed: a part of another plan does not merge.
    pub starts: usize,
    pub seed: u64,
    pub fits: Vec<(usize, Option<Real>)>,
}

impl CalibrationPlan {
    pub fn load(path: &Path) -> Result<CalibrationPlan> {
        read_json(path, "a calibration plan")
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        write_json(path, self)
    }

    /// The best start of the parts: every start exactly once, of this plan.
    pub fn best(&self, parts: Vec<(String, StartsPart)>) -> Result<Option<usize>> {
        let mut items = Vec::new();
        for (name, part) in parts {
            if (part.starts, part.seed) != (self.starts, self.seed) {
                return Err(Error::Usage(format!(
                    "{name}: fitted for another plan ({} starts of seed {}, not {} of seed {})",
                    part.starts, part.seed, self.starts, self.seed
                )));
            }
            items.push((
                name,
                part.fits.into_iter().map(|(k, c)| (k, (k, c))).collect(),
            ));
        }
        let fits = assemble(self.starts, items, |k| format!("start {k}"))?;
        Ok(lowest_chi2(
            fits.into_iter().map(|(k, c)| (k, c.map(|c| c.0))),
        ))
    }
}

impl StartsPart {
    pub fn load(path: &Path) -> Result<StartsPart> {
        read_json(path, "a calibration part")
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        write_json(path, self)
    }
}
