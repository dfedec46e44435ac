//! Diagnosis: which catalogued physical effect is the model missing? Calibrate the
//! baseline, fit every applicable (effect, block) candidate on top of it, penalise
//! added parameters (BIC: ln N each), confirm the best by cross-validation across the
//! experiment files, and explain the winners with the evidence from the comparison.

use crate::experiment::Experiment;
use crate::fit::{
    fit_global, noise_map, uncertain_params, FitOptions, FitParam, FitResult, Misfit, Objective,
};
use crate::metrics::Comparison;
use indexmap::IndexMap;
use rayon::prelude::*;
use serde::Serialize;
use servoscope_engine::diagram::{Diagram, Simulation};
use servoscope_engine::effect::Effect;
use servoscope_engine::error::{Error, Result};
use servoscope_engine::expr::Scope;
use servoscope_engine::registry::Registry;
use servoscope_engine::Model;

/// Error figures of one model version.
#[derive(Clone, Debug, Serialize)]
pub struct Stage {
    /// Mean NRMSE over experiments and channels, as `compare` reports it.
    pub error: f64,
    pub chi2: f64,
    /// Fitted parameters: value and 1-sigma.
    pub params: IndexMap<String, (f64, f64)>,
    #[serde(skip)]
    pub comparison: Option<Comparison>,
}

/// One (effect, block) hypothesis, fitted.
#[derive(Clone, Debug, Serialize)]
pub struct Candidate {
    pub effect: String,
    pub block: String,
    pub error: f64,
    pub chi2: f64,
    pub params: IndexMap<String, (f64, f64)>,
    /// chi2 decrease over the calibrated baseline minus ln N per added parameter.
    pub bic_gain: f64,
    /// chi2 decrease on held-out experiments (2-fold), when computed.
    pub cv_gain: Option<f64>,
    pub significant: bool,
    pub evidence: String,
    #[serde(skip)]
    pub diagram: Diagram,
    #[serde(skip)]
    pub comparison: Option<Comparison>,
}

/// The outcome of a diagnosis.
#[derive(Clone, Debug, Serialize)]
pub struct Diagnosis {
    pub baseline: Stage,
    pub calibrated: Stage,
    pub candidates: Vec<Candidate>,
    /// The id of the best significant effect, or "none".
    pub verdict: String,
    pub n_residuals: usize,
    /// The calibrated model (what "none" leaves the user with).
    #[serde(skip)]
    pub calibrated_diagram: Diagram,
}

impl Diagnosis {
    pub fn best(&self) -> Option<&Candidate> {
        self.candidates.first().filter(|c| c.significant)
    }

    /// The error ladder, as (label, error %) steps: the model's earlier versions on these
    /// experiments (`history`, whose last step is this diagnosis's baseline) or else the
    /// baseline, then the calibrated model and the best effect.
    pub fn ladder(&self, history: &[(String, f64)]) -> Vec<(String, f64)> {
        let mut steps = history.to_vec();
        if steps.is_empty() {
            steps.push(("baseline".to_string(), 100.0 * self.baseline.error));
        }
        steps.push(("calibrated".to_string(), 100.0 * self.calibrated.error));
        if let Some(best) = self.best().filter(|c| c.error.is_finite()) {
            steps.push((
                servoscope_engine::effect::version_label(&best.effect, &best.block),
                100.0 * best.error,
            ));
        }
        steps
    }
}

/// Settings of a diagnosis.
#[derive(Clone, Debug)]
pub struct DiagnoseOptions {
    /// The baseline calibration (run to convergence: candidates are judged against it).
    pub calibrate: FitOptions,
    /// The joint refits of the leading candidates (by default with the phase-free
    /// restart: a candidate whose chatter runs out of phase must not lose to one that
    /// merely absorbs more of the misfit).
    pub fit: FitOptions,
    /// How many leading candidates get cross-validated.
    pub cross_validate: usize,
    /// How many leading candidates are refitted jointly with the uncertain parameters.
    pub refine: usize,
    /// Restrict to these effect ids (empty: all).
    pub only: Vec<String>,
}

impl Default for DiagnoseOptions {
    fn default() -> Self {
        DiagnoseOptions {
            calibrate: FitOptions::default(),
            fit: FitOptions {
                max_iterations: 10,
                tolerance: 1e-4,
                refresh: 1,
                phase_free: true,
            },
            cross_validate: 2,
            refine: 2,
            only: Vec::new(),
        }
    }
}

fn stage(res: &FitResult) -> Stage {
    Stage {
        error: res.after.as_ref().map(|c| c.error).unwrap_or(f64::NAN),
        chi2: res.chi2_after,
        params: res
            .params
            .iter()
            .enumerate()
            .map(|(i, p)| (p.name.clone(), (res.values[i], res.std[i])))
            .collect(),
        comparison: res.after.clone(),
    }
}

/// Writes fitted values into a diagram's parameters.
pub fn with_values(d: &Diagram, res: &FitResult) -> Diagram {
    let mut out = d.clone();
    servoscope_engine::diagram::set_parameters_si(&mut out, &res.scope());
    out
}

/// Fits `model` (all parameters with bounds) starting from its own values; `starts`
/// optionally gives alternative values for some parameters, the best of which seeds
/// the local fit.
#[allow(clippy::too_many_arguments)]
pub fn fit_model(
    model: &Model,
    registry: &Registry,
    exps: &[Experiment],
    sim: &Simulation,
    noise: &crate::fit::NoiseMap,
    opts: &FitOptions,
    starts: &[Scope],
    only: Option<&[String]>,
) -> Result<(FitResult, Vec<FitParam>)> {
    let params = uncertain_params(model, only)?;
    let scope = model.parameters(&Scope::new())?;
    let obj = Objective {
        model,
        registry,
        base: Scope::new(),
        exps,
        sim,
        noise: noise.clone(),
        misfit: Misfit::Time,
    };
    let mut start: Vec<f64> = params.iter().map(|p| scope[&p.name]).collect();
    if !starts.is_empty() {
        let sets: Vec<Vec<f64>> = starts
            .iter()
            .map(|s| {
                params
                    .iter()
                    .zip(&start)
                    .map(|(p, v)| s.get(&p.name).copied().unwrap_or(*v))
                    .collect()
            })
            .collect();
        let best = sets
            .par_iter()
            .map(|v| obj.chi2_at(&params, v))
            .collect::<Vec<_>>()
            .into_iter()
            .enumerate()
            .filter_map(|(i, c)| c.map(|c| (i, c)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((i, _)) = best {
            start = sets[i].clone();
        }
    }
    let res = fit_global(&obj, &params, &start, opts, &|_, _| {})?;
    Ok((res, params))
}

/// Runs the whole diagnosis. `progress` receives short status lines.
pub fn diagnose(
    model: &Model,
    registry: &Registry,
    catalog: &[Effect],
    exps: &[Experiment],
    sim: &Simulation,
    opts: &DiagnoseOptions,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Diagnosis> {
    if exps.is_empty() {
        return Err(Error::Usage("diagnose needs measurements".into()));
    }
    let channels = model.diagram.outport_names();
    let noise = noise_map(exps, &channels);
    let n_params_base = uncertain_params(model, None)?.len();
    progress("baseline");
    let nominal = Objective {
        model,
        registry,
        base: Scope::new(),
        exps,
        sim,
        noise: noise.clone(),
        misfit: Misfit::Time,
    };
    let base_cmp = nominal.comparison(&[], &[])?;
    let baseline = Stage {
        error: base_cmp.error,
        chi2: base_cmp.chi2,
        params: IndexMap::new(),
        comparison: Some(base_cmp),
    };
    progress("calibrating the uncertain parameters");
    let (cal, _) = fit_model(
        model,
        registry,
        exps,
        sim,
        &noise,
        &opts.calibrate,
        &[],
        None,
    )?;
    let calibrated = stage(&cal);
    let n = cal.n_residuals;
    let cal_diagram = with_values(&model.diagram, &cal);
    let cal_model = Model {
        diagram: cal_diagram.clone(),
        source: model.source.clone(),
    };

    let mut jobs: Vec<(Effect, String)> = Vec::new();
    for e in catalog {
        if !opts.only.is_empty() && !opts.only.iter().any(|o| o == e.id) {
            continue;
        }
        for b in e.targets(&cal_diagram) {
            jobs.push((*e, b));
        }
    }
    progress(&format!("screening {} candidates", jobs.len()));
    let penalty = (n as f64).ln();
    let nominal_scope = model.parameters(&Scope::new())?;
    let base_names: Vec<String> = cal.params.iter().map(|p| p.name.clone()).collect();
    // Screening: the effect's own parameters on the calibrated model.
    let screen_opts = FitOptions {
        max_iterations: 4,
        tolerance: 1e-3,
        refresh: 1,
        ..Default::default()
    };
    let mut candidates: Vec<Candidate> = jobs
        .par_iter()
        .filter_map(|(e, b)| {
            let d = e.apply(&cal_diagram, b).ok()?;
            let m = Model {
                diagram: d,
                source: model.source.clone(),
            };
            let names = e.param_names(b);
            let starts = e.start_scopes(b);
            let (res, _) = fit_model(
                &m,
                registry,
                exps,
                sim,
                &noise,
                &screen_opts,
                &starts,
                Some(&names),
            )
            .ok()?;
            progress(&format!(
                "  {} on {b}: chi2/N {:.3} ({} simulations)",
                e.id,
                res.chi2_after / n as f64,
                res.simulations
            ));
            Some(candidate(e, b, &m, &res, &names, calibrated.chi2, penalty))
        })
        .collect();
    candidates.sort_by(|a, b| b.bic_gain.total_cmp(&a.bic_gain));

    // Refinement: the leading candidates fitted jointly with the uncertain parameters,
    // from the calibrated values or the nominal ones, whichever fits better.
    let lead: Vec<usize> = (0..candidates.len())
        .filter(|&i| candidates[i].bic_gain > 0.0)
        .take(opts.refine)
        .collect();
    if !lead.is_empty() {
        progress(&format!("refining {} leading candidates", lead.len()));
    }
    let refined: Vec<(usize, Option<Candidate>)> = lead
        .par_iter()
        .map(|&i| {
            let c = &candidates[i];
            let e = catalog.iter().find(|e| e.id == c.effect).copied();
            let out = e.and_then(|e| {
                let m = Model {
                    diagram: c.diagram.clone(),
                    source: model.source.clone(),
                };
                let names = e.param_names(&c.block);
                let mut from_nominal: Scope = base_names
                    .iter()
                    .map(|k| (k.clone(), nominal_scope[k]))
                    .collect();
                let nominal_base = from_nominal.clone();
                from_nominal.extend(c.params.iter().map(|(k, v)| (k.clone(), v.0)));
                // Starts: the screened values on the calibrated or the nominal parameters,
                // and every catalogued start of the effect on the nominal parameters (the
                // calibration may have bent them to mimic the effect).
                let mut starts = vec![Scope::new(), from_nominal];
                for st in e.start_scopes(&c.block) {
                    let mut sc = nominal_base.clone();
                    sc.extend(st);
                    starts.push(sc);
                }
                let (res, _) =
                    fit_model(&m, registry, exps, sim, &noise, &opts.fit, &starts, None).ok()?;
                Some(candidate(
                    &e,
                    &c.block,
                    &m,
                    &res,
                    &names,
                    calibrated.chi2,
                    penalty,
                ))
            });
            (i, out)
        })
        .collect();
    for (i, c) in refined {
        if let Some(c) = c {
            if c.chi2 < candidates[i].chi2 {
                candidates[i] = c;
            }
        }
    }
    candidates.sort_by(|a, b| b.bic_gain.total_cmp(&a.bic_gain));

    // Cross-validate the leading candidates with a positive penalised gain.
    let folds = fold_split(exps);
    if folds.is_some() {
        progress("cross-validating the leading candidates");
    }
    if let Some((fa, fb)) = &folds {
        let base_test = cross_chi2(
            &cal_model,
            registry,
            exps,
            fa,
            fb,
            sim,
            &noise,
            &FitOptions {
                max_iterations: 6,
                tolerance: 1e-3,
                refresh: 4,
                ..Default::default()
            },
        )?;
        let lead: Vec<usize> = (0..candidates.len())
            .filter(|&i| candidates[i].bic_gain > 0.0)
            .take(opts.cross_validate)
            .collect();
        let cv_opts = FitOptions {
            max_iterations: 6,
            tolerance: 1e-3,
            refresh: 4,
            ..Default::default()
        };
        let gains: Vec<(usize, Option<f64>)> = lead
            .par_iter()
            .map(|&i| {
                let m = Model {
                    diagram: candidates[i].diagram.clone(),
                    source: model.source.clone(),
                };
                let k = catalog
                    .iter()
                    .find(|e| e.id == candidates[i].effect)
                    .map(|e| e.params.len())
                    .unwrap_or(1) as f64;
                let test = cross_chi2(&m, registry, exps, fa, fb, sim, &noise, &cv_opts).ok();
                (i, test.map(|t| base_test - t - k * penalty * 0.5))
            })
            .collect();
        for (i, g) in gains {
            candidates[i].cv_gain = g;
        }
    }
    for c in &mut candidates {
        c.significant = c.bic_gain > 0.0 && c.cv_gain.map(|g| g > 0.0).unwrap_or(folds.is_none());
        c.evidence = evidence(c, &calibrated);
    }
    candidates.sort_by(|a, b| {
        (b.significant, b.bic_gain)
            .partial_cmp(&(a.significant, a.bic_gain))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let verdict = candidates
        .first()
        .filter(|c| c.significant)
        .map(|c| c.effect.clone())
        .unwrap_or_else(|| "none".into());
    let _ = n_params_base;
    Ok(Diagnosis {
        baseline,
        calibrated,
        candidates,
        verdict,
        n_residuals: n,
        calibrated_diagram: cal_diagram,
    })
}

fn candidate(
    e: &Effect,
    block: &str,
    m: &Model,
    res: &FitResult,
    names: &[String],
    chi2_calibrated: f64,
    penalty: f64,
) -> Candidate {
    let st = stage(res);
    Candidate {
        effect: e.id.to_string(),
        block: block.to_string(),
        error: st.error,
        chi2: st.chi2,
        params: st
            .params
            .into_iter()
            .filter(|(p, _)| names.contains(p))
            .collect(),
        bic_gain: chi2_calibrated - res.chi2_after - e.params.len() as f64 * penalty,
        cv_gain: None,
        significant: false,
        evidence: String::new(),
        diagram: with_values(&m.diagram, res),
        comparison: res.after.clone(),
    }
}

/// Two folds of experiments, alternating in file order; None with fewer than two.
fn fold_split(exps: &[Experiment]) -> Option<(Vec<usize>, Vec<usize>)> {
    if exps.len() < 2 {
        return None;
    }
    let a: Vec<usize> = (0..exps.len()).step_by(2).collect();
    let b: Vec<usize> = (1..exps.len()).step_by(2).collect();
    Some((a, b))
}

/// Held-out chi-square: fit on one fold, test on the other, both ways.
#[allow(clippy::too_many_arguments)]
fn cross_chi2(
    model: &Model,
    registry: &Registry,
    exps: &[Experiment],
    fa: &[usize],
    fb: &[usize],
    sim: &Simulation,
    noise: &crate::fit::NoiseMap,
    opts: &FitOptions,
) -> Result<f64> {
    let pick =
        |idx: &[usize]| -> Vec<Experiment> { idx.iter().map(|&i| exps[i].clone()).collect() };
    let (ea, eb) = (pick(fa), pick(fb));
    let mut total = 0.0;
    for (train, test) in [(&ea, &eb), (&eb, &ea)] {
        let (res, params) = fit_model(model, registry, train, sim, noise, opts, &[], None)?;
        let obj = Objective {
            model,
            registry,
            base: Scope::new(),
            exps: test,
            sim,
            noise: noise.clone(),
            misfit: Misfit::Time,
        };
        total += obj
            .chi2_at(&params, &res.values)
            .ok_or_else(|| Error::Usage("held-out simulation failed".into()))?;
    }
    Ok(total)
}

/// Which experiments and channels the candidate repairs, with its parameters.
fn evidence(c: &Candidate, calibrated: &Stage) -> String {
    let (Some(after), Some(before)) = (&c.comparison, &calibrated.comparison) else {
        return String::new();
    };
    let mut fixes: Vec<(f64, String)> = Vec::new();
    for (ea, eb) in after.experiments.iter().zip(&before.experiments) {
        for (ca, cb) in ea.channels.iter().zip(&eb.channels) {
            if cb.chi2 > 0.0 && ca.chi2 < 0.7 * cb.chi2 && cb.chi2 / cb.n.max(1) as f64 > 1.5 {
                fixes.push((
                    cb.chi2 - ca.chi2,
                    format!(
                        "{} {} ({:.3} % -> {:.3} %)",
                        ea.name,
                        ca.channel,
                        100.0 * cb.nrmse,
                        100.0 * ca.nrmse
                    ),
                ));
            }
        }
    }
    fixes.sort_by(|a, b| b.0.total_cmp(&a.0));
    let repairs = if fixes.is_empty() {
        "repairs no channel clearly".to_string()
    } else {
        format!(
            "repairs {}",
            fixes
                .iter()
                .take(4)
                .map(|f| f.1.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let params: Vec<String> = c
        .params
        .iter()
        .map(|(k, (v, s))| format!("{k} = {v:.4e} +- {s:.2e}"))
        .collect();
    format!("{repairs}; {}", params.join(", "))
}
