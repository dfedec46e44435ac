//! Adding a catalogued effect to a model and fitting it, and the model versions this
//! and a diagnosis's proposals become: each new diagram records its error on the data in
//! its history, after the baseline it started from.

use crate::diagnose::{with_values, Candidate, Diagnosis};
use crate::experiment::{check_inputs, data_key, Experiment, Undriven};
use crate::fit::{fit_model, noise_map, uncertain_params, FitOptions, FitResult, Objective};
use crate::metrics::compare;
use servoscope_engine::diagram::{Diagram, Simulation, Version};
use servoscope_engine::effect::{version_label, Effect};
use servoscope_engine::error::{Error, Result};
use servoscope_engine::expr::Scope;
use servoscope_engine::model::Model;
use servoscope_engine::registry::Registry;

/// Settings of [`apply_effect`].
#[derive(Clone, Debug)]
pub struct ApplyOptions {
    /// The fit of the effect's and the uncertain parameters, from the model's values or
    /// the effect's catalogued starts, whichever fits better.
    pub fit: FitOptions,
    /// Bounded parameters kept at the model's values: those the measurements do not
    /// determine. The effect's own parameters are always fitted.
    pub hold: Vec<String>,
}

impl Default for ApplyOptions {
    fn default() -> Self {
        ApplyOptions {
            fit: FitOptions {
                phase_free: true,
                ..FitOptions::default()
            },
            hold: Vec::new(),
        }
    }
}

/// A model with an effect added and fitted.
#[derive(Clone, Debug)]
pub struct Applied {
    /// The new model: the effect on `block`, the fitted values, the version in its history.
    pub diagram: Diagram,
    pub block: String,
    /// The fit of every parameter with bounds of the new model (the effect's included).
    pub fit: FitResult,
    /// Mean NRMSE over experiments and channels before (the model with the overrides)
    /// and after (NaN when the fitted model could not be compared).
    pub error_before: f64,
    pub error_after: f64,
    /// The history entry the new model gained.
    pub version: Version,
    /// Inports the data leave at their defaults.
    pub undriven: Vec<Undriven>,
}

/// Adds `effect` to `block` (needed only when several blocks qualify) of `model` with
/// `overrides` (SI) written into its parameters, then fits the new model on `exps`.
/// `progress` receives short status lines.
#[allow(clippy::too_many_arguments)]
pub fn apply_effect(
    model: &Model,
    registry: &Registry,
    effect: &Effect,
    block: Option<&str>,
    exps: &[Experiment],
    sim: &Simulation,
    overrides: &Scope,
    options: &ApplyOptions,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Applied> {
    let block = target_block(effect, &model.diagram, block)?;
    let model = model.with_overrides(overrides)?;
    let with_effect = Model {
        diagram: effect.apply(&model.diagram, &block).map_err(Error::Usage)?,
        source: model.source.clone(),
    };
    let fitted = fitted_names(&with_effect, &effect.param_names(&block), &options.hold)?;
    if exps.is_empty() {
        return Err(Error::Usage("apply needs measurements".into()));
    }
    let undriven = check_inputs(&model, exps)?;

    progress("comparing the model with the measurements");
    let before = compare(&model, registry, &Scope::new(), exps, sim)?;
    progress(&format!("fitting {} on {block}", effect.id));
    let noise = noise_map(exps, &model.diagram.outport_names());
    let starts = effect.start_scopes(&block);
    let objective = Objective::new(&with_effect, registry, exps, sim, noise);
    let (fit, _) = fit_model(&objective, &options.fit, &starts, fitted.as_deref())?;
    let error_after = fit.after.as_ref().map_or(f64::NAN, |c| c.error);
    let version = Version {
        label: version_label(effect.id, &block),
        data: data_key(exps),
        error_percent: 100.0 * error_after,
    };
    let diagram = versioned(
        with_values(&with_effect.diagram, &fit),
        &version.data,
        before.error,
        &version.label,
        error_after,
    );
    Ok(Applied {
        diagram,
        block,
        fit,
        error_before: before.error,
        error_after,
        version,
        undriven,
    })
}

/// The parameters to fit when some are held: every bounded one but `hold` (None: all).
fn fitted_names(model: &Model, own: &[String], hold: &[String]) -> Result<Option<Vec<String>>> {
    if hold.is_empty() {
        return Ok(None);
    }
    let bounded: Vec<String> = uncertain_params(model, None)?
        .into_iter()
        .map(|p| p.name)
        .collect();
    for h in hold {
        if own.contains(h) {
            return Err(Error::Usage(format!(
                "cannot hold '{h}': the effect's own parameter is always fitted"
            )));
        }
        if !bounded.contains(h) {
            let why = if model.diagram.parameters.contains_key(h) {
                "it has no bounds, so no fit moves it"
            } else {
                "the model has no such parameter"
            };
            return Err(Error::Usage(format!("cannot hold '{h}': {why}")));
        }
    }
    Ok(Some(
        bounded.into_iter().filter(|b| !hold.contains(b)).collect(),
    ))
}

/// The block `effect` goes on: `block` if given, else the only one it can attach to.
pub fn target_block(effect: &Effect, d: &Diagram, block: Option<&str>) -> Result<String> {
    let targets = effect.targets(d);
    match (block, targets.as_slice()) {
        (Some(b), _) => Ok(b.to_string()),
        (None, [one]) => Ok(one.clone()),
        // A block of the right kind that declined says why (already on it, say).
        (None, []) => Err(Error::Usage(
            d.blocks
                .iter()
                .filter(|(_, b)| effect.attaches_to.contains(&b.kind.as_str()))
                .find_map(|(name, _)| effect.apply(d, name).err())
                .unwrap_or_else(|| {
                    format!(
                        "effect '{}' attaches to {}; the model has no such block",
                        effect.id,
                        effect.attaches_to.join(", ")
                    )
                }),
        )),
        (None, many) => Err(Error::Usage(format!(
            "effect '{}' could go on {}; choose one with --block",
            effect.id,
            many.join(", ")
        ))),
    }
}

/// The calibrated model of a diagnosis on `data` (its experiments' [`data_key`]) as the
/// next version of the diagnosed model.
pub fn calibrated_version(d: &Diagnosis, data: &str) -> Diagram {
    versioned(
        d.calibrated_diagram.clone(),
        data,
        d.baseline.error,
        "calibrated",
        d.calibrated.error,
    )
}

/// A candidate of a diagnosis on `data` as the next version of the diagnosed model: what
/// adopting it without refitting gives (`apply_effect` refits from scratch).
pub fn candidate_version(d: &Diagnosis, c: &Candidate, data: &str) -> Diagram {
    versioned(
        c.diagram.clone(),
        data,
        d.baseline.error,
        &version_label(&c.effect, &c.block),
        c.error,
    )
}

/// `diagram` with its version `label` and error on `data` recorded, after the baseline
/// (error `before`) when it is the first version on that data. Errors are mean NRMSE.
fn versioned(mut diagram: Diagram, data: &str, before: f64, label: &str, after: f64) -> Diagram {
    diagram.record_version(data, ("baseline", 100.0 * before), (label, 100.0 * after));
    diagram
}

#[cfg(test)]
mod tests {
    use super::*;
    use servoscope_blocks::effects::effect;

    fn eha_pump() -> Diagram {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/eha_pump.ron");
        servoscope_engine::Model::load(std::path::Path::new(path))
            .unwrap()
            .diagram
    }

    #[test]
    fn held_parameters_are_left_out_of_the_fit_and_bad_names_refused() {
        let m = servoscope_engine::Model::from_diagram(eha_pump());
        let own = ["v3_k_A".to_string()];
        let held = ["R_a".to_string(), "k_TP".to_string()];
        let fitted = fitted_names(&m, &own, &held).unwrap().unwrap();
        assert!(fitted.contains(&"D_p".to_string()) && fitted.contains(&"B_v".to_string()));
        assert!(!fitted.iter().any(|f| held.contains(f)), "{fitted:?}");
        assert_eq!(fitted_names(&m, &own, &[]).unwrap(), None);
        for (name, why) in [
            ("rho", "has no bounds"),
            ("nope", "no such parameter"),
            ("v3_k_A", "always fitted"),
        ] {
            let err = fitted_names(&m, &own, &[name.to_string()]).unwrap_err();
            assert!(err.to_string().contains(why), "{name}: {err}");
        }
    }

    #[test]
    fn a_block_that_declines_says_why() {
        let d = eha_pump();
        let leak = effect("pump_leakage").unwrap();
        assert_eq!(target_block(&leak, &d, None).unwrap(), "pump");
        let once = leak.apply(&d, "pump").unwrap();
        let err = target_block(&leak, &once, None).unwrap_err().to_string();
        assert!(err.contains("already on block 'pump'"), "{err}");
        let rate = effect("spool_rate_limit").unwrap();
        let err = target_block(&rate, &d, None).unwrap_err().to_string();
        assert!(err.contains("the model has no such block"), "{err}");
    }
}
