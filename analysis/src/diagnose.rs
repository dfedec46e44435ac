//! Diagnosis: which catalogued physical effect is the model missing, if any?
//!
//! The phases: calibrate the baseline; stop at the noise floor ("nothing is missing");
//! screen every applicable (effect, block) candidate on the calibrated model, and on the
//! nominal model where the effect moves it towards the data (a calibration may have
//! absorbed the effect); refine the leaders of the better screen jointly with the
//! uncertain parameters from both starts; re-calibrate the baseline from each leader's
//! values, so that a gain the optimiser merely found on the way is not credited to the
//! effect; cross-validate across the experiment files; then judge each candidate by the
//! tests of [`Verdict`] and name the best that passes them all.
//!
//! Gains are penalised likelihood ratios: the chi-square decrease, divided by the
//! dispersion of the richer model when it misfits beyond the noise (quasi-likelihood:
//! real data with unmodelled physics), minus ln N per added parameter (BIC).

use crate::experiment::Experiment;
use crate::fit::{
    best_start, fit_global, fit_model, model_start, FitOptions, FitParam, FitResult, Objective,
};
use crate::metrics::{channel_noise, noise_map, ChannelNoise, Comparison};
use indexmap::IndexMap;
use rayon::prelude::*;
use serde::Serialize;
use servoscope_engine::diagram::{Diagram, Simulation};
use servoscope_engine::effect::{Effect, EffectParam, Size};
use servoscope_engine::error::{Error, Result};
use servoscope_engine::expr::Scope;
use servoscope_engine::registry::Registry;
use servoscope_engine::Model;
use std::ops::Range;

mod judge;
mod noise_floor;
mod plan;
mod profile;
mod unexplained;

pub use judge::{Tests, Verdict};
pub use noise_floor::NoiseFloor;
pub use plan::{gather, DiagnosisPlan, Fitted, Job, Part, Prepared, Screened};
pub use unexplained::Unexplained;

/// Error figures of one model version.
#[derive(Clone, Debug, Serialize)]
pub struct Stage {
    /// Mean NRMSE over experiments and channels, as `compare` reports it.
    pub error: f64,
    pub chi2: f64,
    /// Fitted parameters: value and 1-sigma.
    pub params: IndexMap<String, (f64, f64)>,
    /// Parameter groups the data determine only in combination, in words.
    pub valleys: Vec<String>,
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
    /// The effect's parameters: value and 1-sigma.
    pub params: IndexMap<String, (f64, f64)>,
    /// Penalised likelihood gain over the best baseline (see the module doc).
    pub bic_gain: f64,
    /// The same gain on held-out experiments (2-fold), when computed.
    pub cv_gain: Option<f64>,
    /// The tests of a verdict, as far as they were run.
    pub tests: Tests,
    pub significant: bool,
    pub evidence: String,
    #[serde(skip)]
    pub diagram: Diagram,
    #[serde(skip)]
    pub comparison: Option<Comparison>,
    /// Fitted values of every parameter (the shared ones too), for the warm re-calibration.
    #[serde(skip)]
    values: Scope,
    /// The gain of the effect screened on the nominal model, when screened there:
    /// refinement goes by the better of the two screens.
    #[serde(skip)]
    nominal_gain: Option<f64>,
}

/// The verdict's margins, in the units of the gains (penalised chi-square).
#[derive(Clone, Debug, Serialize)]
pub struct Confidence {
    /// Over "none": the verdict's own gain.
    pub over_none: f64,
    /// Over the next candidate of another effect, when there is one.
    pub runner_up: Option<String>,
    pub over_runner_up: Option<f64>,
}

impl Confidence {
    /// Words for a margin: Kass and Raftery's scale of BIC differences.
    pub fn strength(margin: f64) -> &'static str {
        match margin {
            m if m > 10.0 => "decisive",
            m if m > 6.0 => "strong",
            m if m > 2.0 => "positive",
            _ => "weak",
        }
    }
}

/// The outcome of a diagnosis.
#[derive(Clone, Debug, Serialize)]
pub struct Diagnosis {
    pub baseline: Stage,
    pub calibrated: Stage,
    pub floor: NoiseFloor,
    pub noise: Vec<ChannelNoise>,
    pub candidates: Vec<Candidate>,
    /// The id of the best significant effect, or "none".
    pub verdict: String,
    /// The verdict in words.
    pub summary: String,
    pub confidence: Option<Confidence>,
    /// The channels the final model (the verdict, else the calibration) still misses
    /// clearly, worst first: what no effect of the catalog repairs.
    pub unexplained: Vec<Unexplained>,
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
    /// How many leading candidates are refitted jointly with the uncertain parameters at
    /// most: refinement goes down the ranking until one explains the data to their noise.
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
                restart: true,
            },
            cross_validate: 2,
            refine: 4,
            only: Vec::new(),
        }
    }
}

/// Points of the screen of an effect parameter over its range (on the nominal model).
const RANGE_SCREEN: usize = 5;

/// Writes fitted values into a diagram's parameters.
pub fn with_values(d: &Diagram, res: &FitResult) -> Diagram {
    let mut out = d.clone();
    servoscope_engine::diagram::set_parameters_si(&mut out, &res.scope());
    out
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
    let run = Diagnoser::new(model, registry, catalog, exps, sim, opts, progress)?;
    let prepared = run.prepare()?;
    let screened = run.screen(&prepared, 0..prepared.jobs.len())?;
    run.conclude(&prepared, screened)
}

/// A diagnosis in its three stages, for a fan-out: [`Diagnoser::prepare`] (baseline and
/// calibration), [`Diagnoser::screen`] of any slice of the candidates, and
/// [`Diagnoser::conclude`] (refinement, cross-validation, verdict). Each stage depends only
/// on what the one before wrote, so the stages of a sharded run give the unsharded
/// diagnosis.
pub struct Diagnoser<'a> {
    obj: Objective<'a>,
    catalog: Vec<Effect>,
    opts: &'a DiagnoseOptions,
    progress: &'a (dyn Fn(&str) + Sync),
    noise: Vec<ChannelNoise>,
    /// The model's own parameter values (SI).
    nominal: Scope,
    /// The measurements' sample period (s).
    sample_period: f64,
}

impl<'a> Diagnoser<'a> {
    pub fn new(
        model: &'a Model,
        registry: &'a Registry,
        catalog: &[Effect],
        exps: &'a [Experiment],
        sim: &'a Simulation,
        opts: &'a DiagnoseOptions,
        progress: &'a (dyn Fn(&str) + Sync),
    ) -> Result<Self> {
        if exps.is_empty() {
            return Err(Error::Usage("diagnose needs measurements".into()));
        }
        let channels = model.diagram.outport_names();
        Ok(Diagnoser {
            obj: Objective::new(model, registry, exps, sim, noise_map(exps, &channels)),
            catalog: catalog
                .iter()
                .filter(|e| opts.only.is_empty() || opts.only.iter().any(|o| o == e.id))
                .copied()
                .collect(),
            opts,
            progress,
            noise: channels
                .iter()
                .filter_map(|c| channel_noise(exps, c))
                .collect(),
            nominal: model.parameters(&Scope::new())?,
            sample_period: sample_period(exps),
        })
    }

    /// The baseline, the calibration, and the candidates to screen on it (none once the
    /// calibration explains the data to their noise).
    pub fn prepare(&self) -> Result<Prepared> {
        (self.progress)("baseline");
        let baseline = self.baseline()?;
        (self.progress)("calibrating the uncertain parameters");
        let (cal, _) = fit_model(&self.obj, &self.opts.calibrate, &[], None)?;
        let calibrated = stage(&cal);
        let n = calibrated.comparison.as_ref().map_or(0, |c| c.n).max(1);
        let floor = NoiseFloor::new(
            calibrated.comparison.as_ref(),
            &self.noise,
            calibrated.chi2,
            n,
        );
        let cal_diagram = with_values(&self.obj.model.diagram, &cal);
        let jobs = if floor.reached {
            Vec::new()
        } else {
            self.catalog
                .iter()
                .flat_map(|e| {
                    e.targets(&cal_diagram).into_iter().map(|b| Job {
                        effect: e.id.to_string(),
                        block: b,
                    })
                })
                .collect()
        };
        Ok(Prepared {
            baseline: Fitted::of(&baseline),
            calibrated: Fitted::of(&calibrated),
            n_residuals: n,
            jobs,
            comparisons: baseline.comparison.zip(calibrated.comparison),
        })
    }

    /// The candidates `jobs` of `prepared`, each with the effect's own parameters fitted
    /// on the calibrated model.
    pub fn screen(&self, prepared: &Prepared, jobs: Range<usize>) -> Result<Vec<Screened>> {
        let cal = self.calibrated_diagram(prepared);
        let effects = jobs
            .clone()
            .map(|j| {
                let job = prepared
                    .jobs
                    .get(j)
                    .ok_or_else(|| Error::Usage(format!("the plan has no candidate {j}")))?;
                self.effect(&job.effect).copied().ok_or_else(|| {
                    Error::Usage(format!("candidate {j}: no effect '{}' here", job.effect))
                })
            })
            .collect::<Result<Vec<Effect>>>()?;
        (self.progress)(&format!(
            "screening {} of {} candidates",
            jobs.len(),
            prepared.jobs.len()
        ));
        // Local fits from the catalogued starts: screening ranks, refinement decides.
        let screen_opts = FitOptions {
            max_iterations: 4,
            tolerance: 1e-3,
            refresh: 1,
            restart: false,
            ..Default::default()
        };
        let n = prepared.n_residuals as f64;
        Ok(jobs
            .into_par_iter()
            .zip(effects.par_iter())
            .map(|(j, e)| {
                let b = &prepared.jobs[j].block;
                let fitted = e.apply(&cal, b).ok().and_then(|d| {
                    let m = self.model_of(&d);
                    let names = e.param_names(b);
                    let obj = self.obj.on_model(&m);
                    fit_model(&obj, &screen_opts, &effect_starts(e, b), Some(&names)).ok()
                });
                // A candidate whose screen failed is dropped: no nominal screen for it.
                let nominal = fitted.as_ref().and_then(|_| {
                    self.screen_nominal(e, b, prepared.baseline.chi2.0, &screen_opts)
                });
                if let Some(f) = &nominal {
                    (self.progress)(&format!(
                        "  {} on {b}, on the nominal model: chi2/N {:.3}",
                        e.id,
                        f.chi2.0 / n
                    ));
                }
                if let Some((res, _)) = &fitted {
                    (self.progress)(&format!(
                        "  {} on {b}: chi2/N {:.3} ({} simulations)",
                        e.id,
                        res.chi2_after / n,
                        res.simulations
                    ));
                }
                Screened {
                    job: j,
                    effect: e.id.to_string(),
                    block: b.clone(),
                    fit: fitted.as_ref().map(|(res, _)| Fitted::of(&stage(res))),
                    nominal,
                    comparison: fitted.and_then(|(res, _)| res.after),
                }
            })
            .collect())
    }

    /// The effect's own parameters fitted on the nominal model, where one of its starts
    /// brings the nominal model nearer the data than `chi2_nominal`: a calibration that
    /// absorbed the effect leaves it no gain to screen, the nominal model does not.
    fn screen_nominal(
        &self,
        e: &Effect,
        block: &str,
        chi2_nominal: f64,
        opts: &FitOptions,
    ) -> Option<Fitted> {
        let m = self.model_of(&e.apply(&self.obj.model.diagram, block).ok()?);
        let obj = self.obj.on_model(&m);
        let names = e.param_names(block);
        let starts = nominal_screen_starts(e, block);
        let (params, start, chi2) = model_start(&obj, &starts, Some(&names)).ok()?;
        if chi2? >= chi2_nominal {
            return None;
        }
        let res = crate::fit::fit(&obj, &params, &start, opts, &|_, _| {}).ok()?;
        Some(Fitted::of(&stage(&res)))
    }

    /// The diagnosis from the screened candidates: the leaders refined, the baseline
    /// re-calibrated from their values, cross-validation, and the verdict.
    pub fn conclude(&self, prepared: &Prepared, screened: Vec<Screened>) -> Result<Diagnosis> {
        let (baseline_cmp, calibrated_cmp) = match prepared.comparisons.clone() {
            Some(c) => c,
            None => (
                self.obj.comparison_at(&Scope::new())?,
                self.obj.comparison_at(&prepared.calibrated.scope())?,
            ),
        };
        let mut calibrated = prepared.calibrated.stage(Some(calibrated_cmp));
        let mut cal_diagram = self.calibrated_diagram(prepared);
        let n = prepared.n_residuals;
        let floor = NoiseFloor::new(
            calibrated.comparison.as_ref(),
            &self.noise,
            calibrated.chi2,
            n,
        );
        let mut out = Diagnosis {
            baseline: prepared.baseline.stage(Some(baseline_cmp)),
            calibrated: calibrated.clone(),
            floor: floor.clone(),
            noise: self.noise.clone(),
            candidates: Vec::new(),
            verdict: "none".into(),
            summary: String::new(),
            confidence: None,
            unexplained: Vec::new(),
            n_residuals: n,
            calibrated_diagram: cal_diagram.clone(),
        };
        if floor.reached {
            out.summary = floor.words();
            return Ok(out);
        }

        let mut candidates = self.candidates(&cal_diagram, screened, calibrated.chi2, n)?;
        rank(&mut candidates);
        self.refine(&mut candidates, calibrated.chi2, &floor);
        rank(&mut candidates);
        if let Some(better) = self.recalibrate_warm(&candidates, &cal_diagram, calibrated.chi2)? {
            (self.progress)("a warm re-calibration improves the baseline");
            (calibrated, cal_diagram) = better;
        }
        for c in &mut candidates {
            c.bic_gain = gain(calibrated.chi2, c, n);
        }
        rank(&mut candidates);
        self.cross_validate(&mut candidates, &cal_diagram, n)?;

        let verdict = Verdict::judge(
            &mut candidates,
            &calibrated,
            &self.catalog,
            self.sample_period,
            &out.floor,
            self.obj.exps.len() >= 2,
        );
        out.calibrated = calibrated;
        out.calibrated_diagram = cal_diagram;
        out.verdict = verdict.effect.clone().unwrap_or_else(|| "none".into());
        out.summary = verdict.summary;
        out.confidence = verdict.confidence;
        out.candidates = candidates;
        let last = match out.best() {
            Some(c) => c.comparison.as_ref(),
            None => out.calibrated.comparison.as_ref(),
        };
        if let Some(cmp) = last {
            let inports = self.obj.model.diagram.inport_names();
            out.unexplained = unexplained::unexplained(cmp, self.obj.exps, &inports);
        }
        Ok(out)
    }

    fn model_of(&self, diagram: &Diagram) -> Model {
        Model {
            diagram: diagram.clone(),
            source: self.obj.model.source.clone(),
        }
    }

    fn effect(&self, id: &str) -> Option<&Effect> {
        self.catalog.iter().find(|e| e.id == id)
    }

    /// The nominal model on the data.
    fn baseline(&self) -> Result<Stage> {
        let cmp = self.obj.comparison(&[], &[])?;
        Ok(Stage {
            error: cmp.error,
            chi2: cmp.chi2,
            params: IndexMap::new(),
            valleys: Vec::new(),
            comparison: Some(cmp),
        })
    }

    /// The calibrated model of a plan.
    fn calibrated_diagram(&self, prepared: &Prepared) -> Diagram {
        let mut d = self.obj.model.diagram.clone();
        servoscope_engine::diagram::set_parameters_si(&mut d, &prepared.calibrated.scope());
        d
    }

    /// The screened candidates whose fits succeeded, with their comparisons.
    fn candidates(
        &self,
        cal: &Diagram,
        screened: Vec<Screened>,
        chi2_cal: f64,
        n: usize,
    ) -> Result<Vec<Candidate>> {
        screened
            .into_par_iter()
            .filter_map(|s| {
                let e = self.effect(&s.effect)?;
                let fit = s.fit?;
                let m = self.model_of(&e.apply(cal, &s.block).ok()?);
                let comparison = match s.comparison {
                    Some(c) => c,
                    None => match self.obj.on_model(&m).comparison_at(&fit.scope()) {
                        Ok(c) => c,
                        Err(err) => return Some(Err(err)),
                    },
                };
                let names = e.param_names(&s.block);
                let st = fit.stage(Some(comparison));
                let mut c = candidate(e, &s.block, &m, &fit.scope(), st, &names, chi2_cal, n);
                c.nominal_gain = s
                    .nominal
                    .map(|f| penalised_gain(chi2_cal, f.chi2.0, names.len() as f64, n));
                Some(Ok(c))
            })
            .collect()
    }

    /// The leading candidates fitted jointly with the uncertain parameters, from the
    /// calibration and from the nominal model; the better fit is kept. Once a refined
    /// candidate explains the data to their noise, no other can explain them better, and
    /// the rest keep their screened fits.
    fn refine(&self, candidates: &mut [Candidate], chi2_cal: f64, floor: &NoiseFloor) {
        let lead = promising(candidates, self.opts.refine);
        let n = floor.n_residuals;
        for (k, &i) in lead.iter().enumerate() {
            (self.progress)(&format!(
                "refining {} on {} ({} of {})",
                candidates[i].effect,
                candidates[i].block,
                k + 1,
                lead.len()
            ));
            if let Some(c) = self
                .refit(&candidates[i], chi2_cal, n)
                .filter(|c| c.chi2 < candidates[i].chi2)
            {
                candidates[i] = c;
            }
            if floor.explains(candidates[i].chi2) {
                break;
            }
        }
    }

    fn refit(&self, c: &Candidate, chi2_cal: f64, n: usize) -> Option<Candidate> {
        let e = self.effect(&c.effect)?;
        let m = self.model_of(&c.diagram);
        let obj = self.obj.on_model(&m);
        let params = crate::fit::uncertain_params(&m, None).ok()?;
        let own: Vec<f64> = params.iter().map(|p| c.values[&p.name]).collect();
        let names = e.param_names(&c.block);
        let own_chi2 = obj.chi2_at(&params, &own).unwrap_or(f64::INFINITY);
        let from_nominal = self.nominal_starts(e, &c.block, &c.params);
        let nominal =
            best_start(&obj, &params, &own, &from_nominal).unwrap_or((own.clone(), own_chi2));
        let (nominal, nominal_chi2) = nominal_on_profile(&obj, &params, &names, nominal);
        // The start that fits better gets the global fit, the other a local one.
        let mut starts = [own, nominal];
        if nominal_chi2 < own_chi2 {
            starts.swap(0, 1);
        }
        let local = FitOptions {
            restart: false,
            phase_free: false,
            ..self.opts.fit.clone()
        };
        let fits: Vec<FitResult> = [&self.opts.fit, &local]
            .par_iter()
            .zip(starts.par_iter())
            .filter_map(|(opts, s)| fit_global(&obj, &params, s, opts, &|_, _| {}).ok())
            .collect();
        let best = fits
            .into_iter()
            .min_by(|a, b| a.chi2_after.total_cmp(&b.chi2_after))?;
        let mut best = self.restarted_from_profile(&obj, &params, &names, best, &local);
        widen_to_profiles(&obj, &params, &names, &mut best);
        Some(candidate(
            e,
            &c.block,
            &m,
            &best.scope(),
            stage(&best),
            &names,
            chi2_cal,
            n,
        ))
    }

    /// A one-parameter effect's refit, restarted from the best point of its parameter's
    /// profile where that point beats the refit by more than the dispersion.
    fn restarted_from_profile(
        &self,
        obj: &Objective,
        params: &[FitParam],
        names: &[String],
        fit: FitResult,
        opts: &FitOptions,
    ) -> FitResult {
        let Some(j) = single_parameter(params, names) else {
            return fit;
        };
        let name = &params[j].name;
        let Some((start, chi2)) = profile::best_on_profile(obj, params, &fit.values, j) else {
            return fit;
        };
        if chi2 >= fit.chi2_after - dispersion(fit.chi2_after, fit.n_residuals) {
            return fit;
        }
        (self.progress)(&format!(
            "  {name}'s profile beats its refit at {:.4e}: refitting from there",
            start[j]
        ));
        match fit_global(obj, params, &start, opts, &|_, _| {}) {
            Ok(again) if again.chi2_after < fit.chi2_after => again,
            _ => fit,
        }
    }

    /// Starts on the nominal parameters: the screened effect values and
    /// [`effect_starts`].
    fn nominal_starts(
        &self,
        e: &Effect,
        block: &str,
        screened: &IndexMap<String, (f64, f64)>,
    ) -> Vec<Scope> {
        let mut starts =
            vec![self.on_nominal(screened.iter().map(|(k, v)| (k.clone(), v.0)).collect())];
        starts.extend(
            effect_starts(e, block)
                .into_iter()
                .map(|s| self.on_nominal(s)),
        );
        starts
    }

    /// The model's own parameter values, with `effect_values` over them.
    fn on_nominal(&self, effect_values: Scope) -> Scope {
        let mut s: Scope = self
            .obj
            .model
            .diagram
            .parameters
            .keys()
            .filter_map(|k| Some((k.clone(), *self.nominal.get(k)?)))
            .collect();
        s.extend(effect_values);
        s
    }

    /// The baseline re-calibrated from the values of the shared parameters of each
    /// leader in contention (those cross-validated). Returns the better baseline when one
    /// beats the calibration.
    fn recalibrate_warm(
        &self,
        candidates: &[Candidate],
        cal: &Diagram,
        chi2_cal: f64,
    ) -> Result<Option<(Stage, Diagram)>> {
        let lead = leaders(candidates, self.opts.cross_validate);
        if lead.is_empty() {
            return Ok(None);
        }
        (self.progress)("re-calibrating the baseline from the leaders' values");
        let cal_model = self.model_of(cal);
        let obj = self.obj.on_model(&cal_model);
        let params = crate::fit::uncertain_params(&cal_model, None)?;
        let fits: Vec<FitResult> = lead
            .par_iter()
            .filter_map(|&i| {
                let start: Vec<f64> = params
                    .iter()
                    .map(|p| candidates[i].values.get(&p.name).copied())
                    .collect::<Option<_>>()?;
                crate::fit::fit(&obj, &params, &start, &self.opts.fit, &|_, _| {}).ok()
            })
            .collect();
        Ok(fits
            .into_iter()
            .filter(|f| f.chi2_after < chi2_cal)
            .min_by(|a, b| a.chi2_after.total_cmp(&b.chi2_after))
            .map(|f| (stage(&f), with_values(cal, &f))))
    }

    /// Held-out gains of the leading candidates (two folds of experiment files).
    fn cross_validate(&self, candidates: &mut [Candidate], cal: &Diagram, n: usize) -> Result<()> {
        let Some((fa, fb)) = fold_split(self.obj.exps) else {
            return Ok(());
        };
        (self.progress)("cross-validating the leading candidates");
        // Local fits from the full-data values of each model.
        let cv_opts = FitOptions {
            max_iterations: 6,
            tolerance: 1e-3,
            refresh: 4,
            restart: false,
            ..Default::default()
        };
        let base_test = self.cross_chi2(&self.model_of(cal), &fa, &fb, &cv_opts)?;
        let lead = leaders(candidates, self.opts.cross_validate);
        let gains: Vec<(usize, Option<f64>)> = lead
            .par_iter()
            .map(|&i| {
                let c = &candidates[i];
                let k = self.effect(&c.effect).map_or(1, |e| e.params.len()) as f64;
                let test = self
                    .cross_chi2(&self.model_of(&c.diagram), &fa, &fb, &cv_opts)
                    .ok();
                let dispersion = dispersion(c.chi2, n);
                let penalty = 0.5 * k * (n as f64).ln();
                (i, test.map(|t| (base_test - t) / dispersion - penalty))
            })
            .collect();
        for (i, g) in gains {
            candidates[i].cv_gain = g;
        }
        Ok(())
    }

    /// Held-out chi-square: fit on one fold, test on the other, both ways.
    fn cross_chi2(
        &self,
        model: &Model,
        fa: &[usize],
        fb: &[usize],
        opts: &FitOptions,
    ) -> Result<f64> {
        let exps = self.obj.exps;
        let pick =
            |idx: &[usize]| -> Vec<Experiment> { idx.iter().map(|&i| exps[i].clone()).collect() };
        let (ea, eb) = (pick(fa), pick(fb));
        let obj = self.obj.on_model(model);
        let mut total = 0.0;
        for (train, test) in [(&ea, &eb), (&eb, &ea)] {
            let (res, params) = fit_model(&obj.on_experiments(train), opts, &[], None)?;
            total += obj
                .on_experiments(test)
                .chi2_at(&params, &res.values)
                .ok_or_else(|| Error::Usage("held-out simulation failed".into()))?;
        }
        Ok(total)
    }
}

/// The index in `params` of an effect's only parameter; None for effects of several.
fn single_parameter(params: &[FitParam], names: &[String]) -> Option<usize> {
    let [name] = names else { return None };
    params.iter().position(|p| &p.name == name)
}

/// A one-parameter effect's nominal start, scored, moved to the best point of its
/// parameter's profile over the whole range where that point fits better: a screen of
/// a few points over a rugged chi-square lands in a basin beside the right one.
fn nominal_on_profile(
    obj: &Objective,
    params: &[FitParam],
    names: &[String],
    (values, chi2): (Vec<f64>, f64),
) -> (Vec<f64>, f64) {
    let Some(j) = single_parameter(params, names) else {
        return (values, chi2);
    };
    match profile::best_on_profile(obj, params, &values, j) {
        Some(better) if better.1 < chi2 => better,
        _ => (values, chi2),
    }
}

/// Each effect parameter's uncertainty widened to its profile's interval where that is
/// wider: on a rugged chi-square the curvature of one basin understates it.
fn widen_to_profiles(obj: &Objective, params: &[FitParam], names: &[String], fit: &mut FitResult) {
    let s2 = dispersion(fit.chi2_after, fit.n_residuals);
    for (j, p) in params.iter().enumerate() {
        if !names.contains(&p.name) || !fit.std[j].is_finite() {
            continue;
        }
        let start = 3.0 * fit.std[j] / p.slope(fit.values[j]);
        let sigma =
            profile::sigma_on_profile(obj, params, &fit.values, j, fit.chi2_after, s2, start);
        fit.std[j] = fit.std[j].max(sigma);
    }
}

/// Values of an effect's parameters to start its fits from: the catalogued starts, and
/// each parameter over its whole range (the others off).
fn effect_starts(e: &Effect, block: &str) -> Vec<Scope> {
    let names = e.param_names(block);
    let mut starts = e.start_scopes(block);
    for (j, p) in e.params.iter().enumerate() {
        let fp = FitParam::new(&names[j], p.lo, p.hi);
        for k in 0..RANGE_SCREEN {
            let z = k as f64 / (RANGE_SCREEN - 1) as f64;
            let mut values: Scope = names
                .iter()
                .zip(e.params)
                .map(|(nm, q)| (nm.clone(), q.off))
                .collect();
            values.insert(names[j].clone(), fp.value(z));
            starts.push(values);
        }
    }
    starts
}

/// The starts of the screen on the nominal model: the catalogued ones, and the range of
/// a one-parameter effect. A range point of one parameter of a friction law, the others
/// off, is no friction at all, and each costs a simulation of every experiment.
fn nominal_screen_starts(e: &Effect, block: &str) -> Vec<Scope> {
    if e.params.len() == 1 {
        effect_starts(e, block)
    } else {
        e.start_scopes(block)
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
        valleys: res.valleys(),
        comparison: res.after.clone(),
    }
}

/// The chi-square scale of a model's misfit: 1 at the noise, more when it misfits.
fn dispersion(chi2: f64, n: usize) -> f64 {
    (chi2 / n as f64).max(1.0)
}

/// The penalised gain of `c` over a baseline of chi-square `chi2_ref`.
fn gain(chi2_ref: f64, c: &Candidate, n: usize) -> f64 {
    penalised_gain(chi2_ref, c.chi2, c.params.len() as f64, n)
}

/// The penalised gain of a model of chi-square `chi2` with `k` more parameters.
fn penalised_gain(chi2_ref: f64, chi2: f64, k: f64, n: usize) -> f64 {
    (chi2_ref - chi2) / dispersion(chi2, n) - k * (n as f64).ln()
}

/// A candidate from its fit: the values of every fitted parameter and the fit's figures,
/// of which the effect's own parameters (`names`) are reported.
#[allow(clippy::too_many_arguments)]
fn candidate(
    e: &Effect,
    block: &str,
    m: &Model,
    fitted: &Scope,
    st: Stage,
    names: &[String],
    chi2_calibrated: f64,
    n: usize,
) -> Candidate {
    let mut values = m.parameters(&Scope::new()).unwrap_or_default();
    values.extend(fitted.iter().map(|(k, v)| (k.clone(), *v)));
    let mut diagram = m.diagram.clone();
    servoscope_engine::diagram::set_parameters_si(&mut diagram, fitted);
    let mut c = Candidate {
        effect: e.id.to_string(),
        block: block.to_string(),
        error: st.error,
        chi2: st.chi2,
        params: st
            .params
            .into_iter()
            .filter(|(p, _)| names.contains(p))
            .collect(),
        bic_gain: 0.0,
        cv_gain: None,
        tests: Tests::default(),
        significant: false,
        evidence: String::new(),
        diagram,
        comparison: st.comparison,
        values,
        nominal_gain: None,
    };
    c.bic_gain = gain(chi2_calibrated, &c, n);
    c
}

/// Best first, by penalised gain.
fn rank(candidates: &mut [Candidate]) {
    candidates.sort_by(|a, b| b.bic_gain.total_cmp(&a.bic_gain));
}

/// The first `k` candidates with a positive gain.
fn leaders(candidates: &[Candidate], k: usize) -> Vec<usize> {
    (0..candidates.len())
        .filter(|&i| candidates[i].bic_gain > 0.0)
        .take(k)
        .collect()
}

/// The first `k` candidates with a positive gain from either screen, the best first.
fn promising(candidates: &[Candidate], k: usize) -> Vec<usize> {
    let promise = |c: &Candidate| c.nominal_gain.map_or(c.bic_gain, |g| g.max(c.bic_gain));
    let mut lead: Vec<usize> = (0..candidates.len())
        .filter(|&i| promise(&candidates[i]) > 0.0)
        .collect();
    lead.sort_by(|&a, &b| promise(&candidates[b]).total_cmp(&promise(&candidates[a])));
    lead.truncate(k);
    lead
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

/// The shortest median sample period of the experiments (s).
fn sample_period(exps: &[Experiment]) -> f64 {
    exps.iter()
        .filter_map(|e| {
            let mut dt: Vec<f64> = e.table.time.windows(2).map(|w| w[1] - w[0]).collect();
            if dt.is_empty() {
                return None;
            }
            let mid = dt.len() / 2;
            dt.select_nth_unstable_by(mid, f64::total_cmp);
            Some(dt[mid])
        })
        .filter(|dt| *dt > 0.0)
        .fold(f64::INFINITY, f64::min)
}

/// The distance of an effect parameter's value from its neutral value in standard errors
/// (in log coordinates for a parameter fitted in logs), or None for a shape parameter.
fn departure(p: &EffectParam, value: f64, sigma: f64) -> Option<f64> {
    let neutral = p.neutral?;
    let d = if p.log && value > 0.0 && neutral > 0.0 {
        (value / neutral).ln().abs() / (sigma / value)
    } else {
        (value - neutral).abs() / sigma
    };
    Some(if d.is_nan() { 0.0 } else { d })
}

/// Whether a value is smaller (farther from neutral) than the physically meaningful size.
fn below_meaningful(p: &EffectParam, value: f64, sample_period: f64) -> bool {
    match (p.neutral, p.meaningful) {
        (Some(neutral), size) if size != Size::Any => {
            (value - neutral).abs() < size.threshold(sample_period)
        }
        _ => false,
    }
}
