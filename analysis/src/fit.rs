//! Calibration: fits declared uncertain parameters within their bounds over all
//! experiments at once, by Levenberg-Marquardt on noise-weighted residuals (a
//! likelihood, not an average of relative errors). Reports values, 1-sigma
//! uncertainties and correlations.

use crate::experiment::{run_experiment, Experiment};
use crate::freq::short_time_magnitudes;
use crate::metrics::{compare_trace, noise_level, summarise, Comparison};
pub use crate::metrics::{noise_map, NoiseMap};
use nalgebra::{DMatrix, SymmetricEigen};
use rayon::prelude::*;
use serde::Serialize;
use servoscope_engine::diagram::Simulation;
use servoscope_engine::error::{Error, Result};
use servoscope_engine::expr::Scope;
use servoscope_engine::registry::Registry;
use servoscope_engine::Model;

/// A parameter to fit: its name and SI bounds.
#[derive(Clone, Debug, Serialize)]
pub struct FitParam {
    pub name: String,
    pub lo: f64,
    pub hi: f64,
    /// Fitted in log coordinates (positive bounds spanning two decades or more).
    pub log: bool,
}

impl FitParam {
    pub fn new(name: &str, lo: f64, hi: f64) -> Self {
        FitParam {
            name: name.into(),
            lo,
            hi,
            log: lo > 0.0 && hi / lo >= 100.0,
        }
    }
    /// SI value of normalised coordinate z in [0, 1].
    pub fn value(&self, z: f64) -> f64 {
        let z = z.clamp(0.0, 1.0);
        if self.log {
            self.lo * (self.hi / self.lo).powf(z)
        } else {
            self.lo + z * (self.hi - self.lo)
        }
    }
    /// Normalised coordinate of an SI value (clamped into the bounds).
    pub fn coordinate(&self, v: f64) -> f64 {
        let z = if self.log {
            (v.max(self.lo) / self.lo).ln() / (self.hi / self.lo).ln()
        } else {
            (v - self.lo) / (self.hi - self.lo)
        };
        z.clamp(0.0, 1.0)
    }
    /// d value / d z at v (for uncertainties).
    pub fn slope(&self, v: f64) -> f64 {
        if self.log {
            v * (self.hi / self.lo).ln()
        } else {
            self.hi - self.lo
        }
    }
}

/// What a fit found.
#[derive(Clone, Debug, Serialize)]
pub struct FitResult {
    pub params: Vec<FitParam>,
    pub initial: Vec<f64>,
    pub values: Vec<f64>,
    /// 1-sigma uncertainty of each value (from the Gauss-Newton covariance).
    pub std: Vec<f64>,
    /// Correlation matrix, row-major.
    pub correlation: Vec<Vec<f64>>,
    pub chi2_before: f64,
    pub chi2_after: f64,
    pub n_residuals: usize,
    pub iterations: usize,
    pub simulations: usize,
    #[serde(skip)]
    pub after: Option<Comparison>,
}

/// Correlation of two estimates above which the data determine only their combination.
const VALLEY: f64 = 0.95;

impl FitResult {
    /// Pairs of parameters the data determine only in combination, in words: a strong
    /// positive correlation of the estimates leaves their ratio determined, a negative
    /// one their product.
    pub fn valleys(&self) -> Vec<String> {
        let mut out = Vec::new();
        for i in 0..self.params.len() {
            for j in i + 1..self.params.len() {
                let r = self.correlation[i][j];
                if r.abs() > VALLEY {
                    let (a, b) = (&self.params[i].name, &self.params[j].name);
                    let combination = if r > 0.0 {
                        format!("{a}/{b}")
                    } else {
                        format!("{a}*{b}")
                    };
                    out.push(format!(
                        "{a} and {b} are determined here only as {combination} (correlation {r:.3})"
                    ));
                }
            }
        }
        out
    }

    /// The fitted values as overrides.
    pub fn scope(&self) -> Scope {
        self.params
            .iter()
            .zip(&self.values)
            .map(|(p, v)| (p.name.clone(), *v))
            .collect()
    }
}

/// Options of a fit.
#[derive(Clone, Debug)]
pub struct FitOptions {
    pub max_iterations: usize,
    /// Relative decrease of chi-square below which the fit stops.
    pub tolerance: f64,
    /// Finite-difference Jacobian every this many iterations; Broyden rank-one
    /// updates in between (1: always finite differences).
    pub refresh: usize,
    /// When the fit ends far above the noise, also try a phase-free start: a fit of the
    /// short-time spectra ([`Misfit::Spectra`]), then of the time series from there.
    pub phase_free: bool,
    /// When the local fit ends far above the noise, restart it from the best of a
    /// one-at-a-time design over the bounds ([`fit_global`]).
    pub restart: bool,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            max_iterations: 25,
            tolerance: 1e-5,
            refresh: 1,
            phase_free: false,
            restart: true,
        }
    }
}

/// The uncertain parameters of a model: those with bounds, optionally only `names`.
pub fn uncertain_params(model: &Model, names: Option<&[String]>) -> Result<Vec<FitParam>> {
    let scope = Scope::new();
    let mut out = Vec::new();
    for (name, p) in &model.diagram.parameters {
        if let Some(wanted) = names {
            if !wanted.contains(name) {
                continue;
            }
        }
        let (_, bounds) =
            servoscope_engine::compile::parameter_si(name, p, &scope).unwrap_or((0.0, p.bounds));
        match bounds {
            Some((lo, hi)) if lo < hi => out.push(FitParam::new(name, lo, hi)),
            Some(_) => {
                return Err(Error::Usage(format!(
                    "parameter '{name}': bounds must be (low, high) with low < high"
                )))
            }
            None if names.is_some() => {
                return Err(Error::Usage(format!(
                    "parameter '{name}' has no bounds; give it `bounds: (lo, hi)` to fit it"
                )))
            }
            None => {}
        }
    }
    if let Some(wanted) = names {
        for w in wanted {
            if !model.diagram.parameters.contains_key(w) {
                return Err(Error::Usage(format!(
                    "no model parameter '{w}' to fit{}",
                    servoscope_engine::suggest::did_you_mean(
                        w,
                        model.diagram.parameters.keys().map(|s| s.as_str())
                    )
                )));
            }
        }
    }
    Ok(out)
}

/// What the residuals compare.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Misfit {
    /// Sample by sample, over each channel's noise: the likelihood.
    #[default]
    Time,
    /// Short-time spectra ([`short_time_magnitudes`] of segments of [`SEGMENT`]
    /// samples), over the noise's: blind to where oscillation cycles fall, so a model
    /// whose chatter or ringing runs out of phase with the measurement still sees how far
    /// its frequency is off (cycle skipping, as in waveform inversion).
    Spectra,
}

/// Segment length of [`Misfit::Spectra`] (samples).
pub const SEGMENT: usize = 128;

/// Evaluates the model on all experiments for one parameter set.
pub struct Objective<'a> {
    pub model: &'a Model,
    pub registry: &'a Registry,
    pub base: Scope,
    pub exps: &'a [Experiment],
    pub sim: &'a Simulation,
    pub noise: NoiseMap,
    pub misfit: Misfit,
}

impl<'a> Objective<'a> {
    /// The likelihood of `model` on `exps` (time-domain residuals over each channel's noise).
    pub fn new(
        model: &'a Model,
        registry: &'a Registry,
        exps: &'a [Experiment],
        sim: &'a Simulation,
        noise: NoiseMap,
    ) -> Self {
        Objective {
            model,
            registry,
            base: Scope::new(),
            exps,
            sim,
            noise,
            misfit: Misfit::Time,
        }
    }

    /// The same objective for another model (a candidate structure).
    pub fn on_model<'b>(&'b self, model: &'b Model) -> Objective<'b> {
        Objective {
            model,
            ..self.with_misfit(self.misfit)
        }
    }

    /// The same objective on other experiments (a fold of a cross-validation).
    pub fn on_experiments<'b>(&'b self, exps: &'b [Experiment]) -> Objective<'b> {
        Objective {
            exps,
            ..self.with_misfit(self.misfit)
        }
    }

    /// The same objective with another misfit.
    pub fn with_misfit(&self, misfit: Misfit) -> Objective<'_> {
        Objective {
            model: self.model,
            registry: self.registry,
            base: self.base.clone(),
            exps: self.exps,
            sim: self.sim,
            noise: self.noise.clone(),
            misfit,
        }
    }

    fn scope(&self, params: &[FitParam], values: &[f64]) -> Scope {
        let mut s = self.base.clone();
        for (p, v) in params.iter().zip(values) {
            s.insert(p.name.clone(), *v);
        }
        s
    }

    /// Weighted residuals of experiment `e` (None when the simulation fails).
    fn residuals_of(&self, scope: &Scope, e: &Experiment) -> Option<Vec<f64>> {
        let tr = run_experiment(self.model, self.registry, scope, e, self.sim).ok()?;
        let mut r = Vec::new();
        for (c, name) in tr.names.iter().enumerate() {
            let Some(meas) = e.table.column(name) else {
                continue;
            };
            let sigma = self
                .noise
                .get(&(e.name.clone(), name.clone()))
                .copied()
                .unwrap_or_else(|| noise_level(meas));
            let sim = &tr.values[c];
            let spectra = match self.misfit {
                Misfit::Time => None,
                Misfit::Spectra => Some((
                    short_time_magnitudes(sim, SEGMENT),
                    short_time_magnitudes(meas, SEGMENT),
                )),
            };
            match spectra {
                Some((s, m)) if !m.is_empty() && s.len() == m.len() => {
                    r.extend(s.iter().zip(&m).map(|(s, m)| (s - m) / sigma))
                }
                _ => r.extend(sim.iter().zip(meas).map(|(s, m)| (s - m) / sigma)),
            }
        }
        r.iter().all(|v| v.is_finite()).then_some(r)
    }

    /// All weighted residuals for a set of parameter vectors, simulated in parallel.
    fn residuals_many(&self, params: &[FitParam], sets: &[Vec<f64>]) -> Vec<Option<Vec<f64>>> {
        let jobs: Vec<(usize, usize)> = (0..sets.len())
            .flat_map(|s| (0..self.exps.len()).map(move |e| (s, e)))
            .collect();
        let scopes: Vec<Scope> = sets.iter().map(|v| self.scope(params, v)).collect();
        let parts: Vec<Option<Vec<f64>>> = jobs
            .par_iter()
            .map(|&(s, e)| self.residuals_of(&scopes[s], &self.exps[e]))
            .collect();
        let mut out = Vec::with_capacity(sets.len());
        for s in 0..sets.len() {
            let mut all = Vec::new();
            let mut ok = true;
            for e in 0..self.exps.len() {
                match &parts[s * self.exps.len() + e] {
                    Some(r) => all.extend_from_slice(r),
                    None => ok = false,
                }
            }
            out.push(ok.then_some(all));
        }
        out
    }

    /// Chi-square at a parameter set (None when a simulation fails).
    pub fn chi2_at(&self, params: &[FitParam], values: &[f64]) -> Option<f64> {
        self.residuals_many(params, &[values.to_vec()])
            .pop()
            .flatten()
            .map(|r| chi2(&r))
    }

    /// Chi-square at each of `sets`, simulated in parallel (None where one fails).
    pub fn chi2_many(&self, params: &[FitParam], sets: &[Vec<f64>]) -> Vec<Option<f64>> {
        self.residuals_many(params, sets)
            .into_iter()
            .map(|r| r.map(|r| chi2(&r)))
            .collect()
    }

    /// Comparison at a parameter set, with the fit's noise levels.
    pub fn comparison(&self, params: &[FitParam], values: &[f64]) -> Result<Comparison> {
        let fitted: Scope = params
            .iter()
            .zip(values)
            .map(|(p, v)| (p.name.clone(), *v))
            .collect();
        self.comparison_at(&fitted)
    }

    /// Comparison with `values` over the base (what a fit's `after` holds for its values).
    pub fn comparison_at(&self, values: &Scope) -> Result<Comparison> {
        let mut scope = self.base.clone();
        scope.extend(values.iter().map(|(k, v)| (k.clone(), *v)));
        let fits = self
            .exps
            .par_iter()
            .map(|e| {
                let tr = run_experiment(self.model, self.registry, &scope, e, self.sim)?;
                let noise = |c: &str| self.noise.get(&(e.name.clone(), c.to_string())).copied();
                Ok(compare_trace(e, &tr, Some(&noise)))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(summarise(fits))
    }
}

/// Fits the model's uncertain parameters (all with bounds, or only `only`) from its own
/// values; `starts` optionally gives alternative values for some parameters, the best of
/// which seeds the fit.
pub fn fit_model(
    obj: &Objective,
    opts: &FitOptions,
    starts: &[Scope],
    only: Option<&[String]>,
) -> Result<(FitResult, Vec<FitParam>)> {
    let (params, start, _) = model_start(obj, starts, only)?;
    let res = fit_global(obj, &params, &start, opts, &|_, _| {})?;
    Ok((res, params))
}

/// The model's uncertain parameters (all with bounds, or only `only`) and the values to
/// fit them from: the best of `starts` over the model's own values, with its chi-square,
/// or the model's own values (and no chi-square) when no start simulates.
pub fn model_start(
    obj: &Objective,
    starts: &[Scope],
    only: Option<&[String]>,
) -> Result<(Vec<FitParam>, Vec<f64>, Option<f64>)> {
    let params = uncertain_params(obj.model, only)?;
    let scope = obj.model.parameters(&obj.base)?;
    let own: Vec<f64> = params.iter().map(|p| scope[&p.name]).collect();
    Ok(match best_start(obj, &params, &own, starts) {
        Some((start, chi2)) => (params, start, Some(chi2)),
        None => (params, own, None),
    })
}

/// The best of `starts` (each overriding some of `own`), with its chi-square; None when
/// none simulates.
pub fn best_start(
    obj: &Objective,
    params: &[FitParam],
    own: &[f64],
    starts: &[Scope],
) -> Option<(Vec<f64>, f64)> {
    let sets: Vec<Vec<f64>> = starts
        .iter()
        .map(|s| {
            params
                .iter()
                .zip(own)
                .map(|(p, v)| s.get(&p.name).copied().unwrap_or(*v))
                .collect()
        })
        .collect();
    let scores = obj.residuals_many(params, &sets);
    let (best, score) = scores
        .iter()
        .enumerate()
        .filter_map(|(i, r)| r.as_ref().map(|r| (i, chi2(r))))
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    Some((sets[best].clone(), score))
}

/// A restart of [`fit_global`] must bring chi-square below this fraction of the local
/// fit's.
const RESTART_GAIN: f64 = 0.9;

/// Damping after a successful step: shrinks fast, and to nearly nothing, so that steps
/// along a narrow valley (parameters determined only in combination, whose curvature is
/// a millionth of the others') become Gauss-Newton steps instead of crawling.
const LAMBDA_DOWN: f64 = 0.1;
const LAMBDA_MIN: f64 = 1e-12;

/// The largest finite-difference step (normalised coordinates) of [`fit`].
const MAX_FD_STEP: f64 = 1e-2;

fn chi2(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// Levenberg-Marquardt in coordinates normalised to the bounds (each parameter in
/// [0, 1]), steps projected back into the box. `start` gives initial SI values.
pub fn fit(
    obj: &Objective,
    params: &[FitParam],
    start: &[f64],
    opts: &FitOptions,
    progress: &(dyn Fn(usize, f64) + Sync),
) -> Result<FitResult> {
    let p = params.len();
    let to_si = |z: &[f64]| si_values(params, z);
    let mut z: Vec<f64> = params
        .iter()
        .zip(start)
        .map(|(fp, v)| fp.coordinate(*v))
        .collect();
    let mut sims = obj.exps.len();
    let r0 = obj
        .residuals_many(params, &[to_si(&z)])
        .pop()
        .flatten()
        .ok_or_else(|| {
            Error::Usage("the model fails to simulate at the starting parameters".into())
        })?;
    let chi2_before = chi2(&r0);
    let mut r = r0;
    let mut cost = chi2_before;
    let mut lambda = 1e-3;
    let mut jtj = vec![0.0; p * p];
    let mut iterations = 0;
    let mut jac: Vec<Vec<f64>> = Vec::new();
    let mut since_fd = usize::MAX;
    // Finite-difference step in normalised coordinates. It grows tenfold (to at most
    // 1e-2) when a fresh Jacobian gives no descent: on a rough objective (stick-slip
    // friction, adaptive-step solver noise) a small step sees only the roughness.
    let mut fd_step = 1e-4;
    'iterations: for it in 0..opts.max_iterations {
        iterations = it + 1;
        progress(it, cost);
        if since_fd >= opts.refresh.max(1) {
            // Forward-difference Jacobian, one perturbed parameter set per column.
            let h: Vec<f64> = z
                .iter()
                .map(|zi| {
                    if *zi > 1.0 - 10.0 * fd_step {
                        -fd_step
                    } else {
                        fd_step
                    }
                })
                .collect();
            let sets: Vec<Vec<f64>> = (0..p)
                .map(|j| {
                    let mut zz = z.clone();
                    zz[j] += h[j];
                    to_si(&zz)
                })
                .collect();
            sims += p * obj.exps.len();
            let cols = obj.residuals_many(params, &sets);
            jac = cols
                .into_iter()
                .enumerate()
                .map(|(j, c)| match c {
                    Some(c) => c.iter().zip(&r).map(|(a, b)| (a - b) / h[j]).collect(),
                    None => vec![0.0; r.len()],
                })
                .collect();
            since_fd = 0;
        }
        let fresh = since_fd == 0;
        let mut g = vec![0.0; p];
        for a in 0..p {
            g[a] = jac[a].iter().zip(&r).map(|(x, y)| x * y).sum();
            for b in a..p {
                let v: f64 = jac[a].iter().zip(&jac[b]).map(|(x, y)| x * y).sum();
                jtj[a * p + b] = v;
                jtj[b * p + a] = v;
            }
        }
        // Try damped steps until one lowers chi-square.
        let mut improved = false;
        for _ in 0..8 {
            let mut a = jtj.clone();
            for i in 0..p {
                a[i * p + i] += lambda * jtj[i * p + i].max(1e-12);
            }
            let mut piv = vec![0; p];
            let mut step: Vec<f64> = g.iter().map(|v| -v).collect();
            if servoscope_engine::solver::dense::lu_factor(&mut a, p, &mut piv).is_err() {
                lambda *= 10.0;
                continue;
            }
            servoscope_engine::solver::dense::lu_solve(&a, p, &piv, &mut step);
            let z_new: Vec<f64> = z
                .iter()
                .zip(&step)
                .map(|(zi, s)| (zi + s).clamp(0.0, 1.0))
                .collect();
            let blocked = z
                .iter()
                .zip(&step)
                .all(|(zi, si)| (*zi <= 0.0 && *si <= 0.0) || (*zi >= 1.0 && *si >= 0.0));
            if blocked {
                // Every step leaves the box: with a fresh Jacobian, a minimum on its
                // bounds; else refresh the Jacobian.
                if fresh {
                    break 'iterations;
                }
                break;
            }
            if z_new == z {
                // too small to move in f64: a failed trial, without simulating it
                lambda *= 10.0;
                continue;
            }
            sims += obj.exps.len();
            match obj.residuals_many(params, &[to_si(&z_new)]).pop().flatten() {
                Some(r_new) if chi2(&r_new) < cost => {
                    let (z_new, r_new) = if (cost - chi2(&r_new)) < EXTEND_BELOW * cost {
                        let (z_new, r_new, extra) = extend(obj, params, &z, z_new, r_new);
                        sims += extra * obj.exps.len();
                        (z_new, r_new)
                    } else {
                        (z_new, r_new)
                    };
                    let c_new = chi2(&r_new);
                    let rel = (cost - c_new) / cost.max(1e-300);
                    broyden(&mut jac, &z, &z_new, &r, &r_new);
                    since_fd += 1;
                    z = z_new;
                    r = r_new;
                    cost = c_new;
                    lambda = (lambda * LAMBDA_DOWN).max(LAMBDA_MIN);
                    improved = true;
                    if fresh && rel < VALLEY_CRAWL {
                        if let Some((z_v, r_v, tried)) = valley_step(obj, params, &z, &jac, cost) {
                            z = z_v;
                            r = r_v;
                            cost = chi2(&r);
                            since_fd = usize::MAX;
                            sims += tried * obj.exps.len();
                            break;
                        }
                    }
                    if rel < opts.tolerance && !fresh {
                        // judge convergence with a fresh Jacobian
                        since_fd = usize::MAX;
                    } else if rel < opts.tolerance {
                        break 'iterations;
                    }
                    break;
                }
                _ => lambda *= 10.0,
            }
        }
        if !improved && fresh {
            if fd_step >= MAX_FD_STEP {
                break;
            }
            fd_step *= 10.0;
            since_fd = usize::MAX;
            lambda = 1e-3;
            continue;
        }
        if !improved {
            // the updated Jacobian misled the step: refresh it and undo the damping
            since_fd = usize::MAX;
            lambda = (lambda * 1e-8).max(1e-3);
        }
    }
    finish(
        obj,
        params,
        start,
        &z,
        &to_si,
        &jac,
        cost,
        chi2_before,
        r.len(),
        iterations,
        sims,
    )
}

/// SI values of normalised coordinates.
fn si_values(params: &[FitParam], z: &[f64]) -> Vec<f64> {
    params.iter().zip(z).map(|(fp, zi)| fp.value(*zi)).collect()
}

/// J^T J of a Jacobian stored by columns.
fn gram(jac: &[Vec<f64>]) -> DMatrix<f64> {
    let p = jac.len();
    DMatrix::from_fn(p, p, |i, j| {
        jac[i].iter().zip(&jac[j]).map(|(x, y)| x * y).sum::<f64>()
    })
}

/// An accepted step that gains less than this share of chi-square is extended ([`extend`]);
/// a step that gains more is a good Gauss-Newton step already.
const EXTEND_BELOW: f64 = 1e-2;

/// Longest extension of an accepted step, as a multiple of it.
const MAX_EXTENSION: u32 = 6;

/// Extends an accepted step z -> z_new along its own direction, doubling it while chi-square
/// keeps falling: in a narrow valley (parameters determined only in combination) the
/// finite-difference Jacobian overstates the curvature along the floor, and Gauss-Newton
/// steps shrink to a crawl although the floor keeps falling. Returns the point reached,
/// its residuals and how many extensions were simulated.
fn extend(
    obj: &Objective,
    params: &[FitParam],
    z: &[f64],
    z_new: Vec<f64>,
    r_new: Vec<f64>,
) -> (Vec<f64>, Vec<f64>, usize) {
    let to_si = |z: &[f64]| si_values(params, z);
    let step: Vec<f64> = z_new.iter().zip(z).map(|(a, b)| a - b).collect();
    let (mut best_z, mut best_r) = (z_new, r_new);
    let mut tried = 0;
    for k in 1..=MAX_EXTENSION {
        let factor = f64::from(1u32 << k);
        let trial: Vec<f64> = z
            .iter()
            .zip(&step)
            .map(|(zi, s)| (zi + factor * s).clamp(0.0, 1.0))
            .collect();
        if trial == best_z {
            break;
        }
        tried += 1;
        match obj.residuals_many(params, &[to_si(&trial)]).pop().flatten() {
            Some(r) if chi2(&r) < chi2(&best_r) => (best_z, best_r) = (trial, r),
            _ => break,
        }
    }
    (best_z, best_r, tried)
}

/// A Gauss-Newton step that gains less than this share of chi-square is crawling: the
/// fit then also searches along the sloppiest direction ([`valley_step`]).
const VALLEY_CRAWL: f64 = 1e-3;

/// Normalised trial step of [`valley_step`].
const VALLEY_STEP: f64 = 0.05;

/// A line search along the sloppiest direction of J^T J (the floor of a valley where the
/// data determine parameters only in combination): chi-square at +-[`VALLEY_STEP`] and at
/// the vertex of the parabola through them. Returns the best point when it lowers `cost`,
/// with its residuals and the number of parameter sets simulated.
fn valley_step(
    obj: &Objective,
    params: &[FitParam],
    z: &[f64],
    jac: &[Vec<f64>],
    cost: f64,
) -> Option<(Vec<f64>, Vec<f64>, usize)> {
    let p = params.len();
    if jac.len() != p || p < 2 {
        return None;
    }
    let jtj = gram(jac);
    let eigen = SymmetricEigen::new(jtj);
    let k = eigen.eigenvalues.imin();
    let v = eigen.eigenvectors.column(k).into_owned();
    let at = |t: f64| -> Vec<f64> { (0..p).map(|i| (z[i] + t * v[i]).clamp(0.0, 1.0)).collect() };
    let to_si = |z: &[f64]| si_values(params, z);
    let sides = [at(VALLEY_STEP), at(-VALLEY_STEP)];
    let side_r = obj.residuals_many(params, &[to_si(&sides[0]), to_si(&sides[1])]);
    let mut best: Option<(Vec<f64>, Vec<f64>)> = None;
    let mut best_cost = cost;
    let mut consider = |zz: Vec<f64>, r: Option<Vec<f64>>| {
        if let Some(r) = r {
            let c = chi2(&r);
            if c < best_cost {
                best_cost = c;
                best = Some((zz, r));
            }
        }
    };
    let f: Vec<Option<f64>> = side_r.iter().map(|r| r.as_ref().map(|r| chi2(r))).collect();
    let mut tried = 2;
    if let (Some(fp), Some(fm)) = (f[0], f[1]) {
        let curvature = fp + fm - 2.0 * cost;
        if curvature > 0.0 {
            let t = (0.5 * VALLEY_STEP * (fm - fp) / curvature)
                .clamp(-4.0 * VALLEY_STEP, 4.0 * VALLEY_STEP);
            let zz = at(t);
            tried += 1;
            let r = obj.residuals_many(params, &[to_si(&zz)]).pop().flatten();
            consider(zz, r);
        }
    }
    for (zz, r) in sides.into_iter().zip(side_r) {
        consider(zz, r);
    }
    best.map(|(zz, r)| (zz, r, tried))
}

/// Levenberg-Marquardt with a global fallback: when the local fit ends far above the
/// noise (chi-square per residual above 2), it restarts from the best of a one-at-a-time
/// design over the bounds (each parameter at 20 % and 80 % of its range). The restart
/// is kept only when it lowers chi-square by at least 10 %. A smaller gain is another
/// compromise of a model that misfits (real data), often bought by moving a parameter
/// the data hardly determine to a design value, and the answer nearer the start (the
/// engineer's values) predicts other data better. With `opts.phase_free`, a fit that
/// still ends far above the noise restarts once more, under the same rule: the short-time
/// spectra are fitted from the same start, then the time series from there. The time
/// fit's own answer is no start for it: on a plateau of out-of-phase cycles it wanders
/// (stick-slip chatter at the hydraulic resonance drove the Stribeck velocity to its
/// bound).
pub fn fit_global(
    obj: &Objective,
    params: &[FitParam],
    start: &[f64],
    opts: &FitOptions,
    progress: &(dyn Fn(usize, f64) + Sync),
) -> Result<FitResult> {
    let best = fit_designs(obj, params, start, opts, progress)?;
    if !opts.phase_free
        || !far_above_noise(&best)
        || params.is_empty()
        || obj.misfit == Misfit::Spectra
    {
        return Ok(best);
    }
    let spectra = obj.with_misfit(Misfit::Spectra);
    let Ok(coarse) = fit(&spectra, params, start, opts, progress) else {
        return Ok(best);
    };
    match fit(obj, params, &coarse.values, opts, progress) {
        Ok(again) => Ok(keep_restart(best, again, coarse.simulations)),
        Err(_) => Ok(best),
    }
}

fn far_above_noise(res: &FitResult) -> bool {
    res.chi2_after > 2.0 * res.n_residuals as f64
}

/// The restart when it gains enough over `local` (see [`RESTART_GAIN`]), else `local`;
/// either way with the simulations of both and `extra` more.
fn keep_restart(mut local: FitResult, mut again: FitResult, extra: usize) -> FitResult {
    if again.chi2_after < RESTART_GAIN * local.chi2_after {
        again.initial = local.initial;
        again.chi2_before = local.chi2_before;
        again.simulations += local.simulations + extra;
        again
    } else {
        local.simulations += again.simulations + extra;
        local
    }
}

/// The local fit, and the restart from the best one-at-a-time design.
fn fit_designs(
    obj: &Objective,
    params: &[FitParam],
    start: &[f64],
    opts: &FitOptions,
    progress: &(dyn Fn(usize, f64) + Sync),
) -> Result<FitResult> {
    let local = fit(obj, params, start, opts, progress)?;
    if !opts.restart || !far_above_noise(&local) || params.is_empty() {
        return Ok(local);
    }
    let mut designs = Vec::new();
    for j in 0..params.len() {
        for z in [0.2, 0.8] {
            let mut v = local.values.clone();
            v[j] = params[j].value(z);
            designs.push(v);
        }
    }
    let scores = obj.residuals_many(params, &designs);
    let best = scores
        .iter()
        .enumerate()
        .filter_map(|(i, r)| r.as_ref().map(|r| (i, chi2(r))))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    let mut local = local;
    local.simulations += designs.len() * obj.exps.len();
    let Some((i, c)) = best else { return Ok(local) };
    if c >= local.chi2_after {
        return Ok(local);
    }
    let again = fit(obj, params, &designs[i], opts, progress)?;
    Ok(keep_restart(local, again, 0))
}

/// Broyden's rank-one update of the Jacobian (columns) after a step z -> z_new.
fn broyden(jac: &mut [Vec<f64>], z: &[f64], z_new: &[f64], r: &[f64], r_new: &[f64]) {
    let dz: Vec<f64> = z_new.iter().zip(z).map(|(a, b)| a - b).collect();
    let dd: f64 = dz.iter().map(|v| v * v).sum();
    if dd == 0.0 || jac.len() != dz.len() {
        return;
    }
    for k in 0..r.len() {
        let pred: f64 = (0..dz.len()).map(|j| jac[j][k] * dz[j]).sum();
        let u = (r_new[k] - r[k] - pred) / dd;
        for j in 0..dz.len() {
            jac[j][k] += u * dz[j];
        }
    }
}

/// Eigenvalues of J^T J below this share of the largest (and always the smallest) are
/// sloppy directions: there the finite-difference Jacobian's noise, not the data, may set
/// the curvature.
const SLOPPY: f64 = 1e-2;

/// Normalised step along a sloppy direction at which its curvature is measured.
const PROFILE_STEP: f64 = 0.02;

/// Covariance of the estimates in normalised coordinates, s^2 (J^T J)^-1, with the
/// curvature along each sloppy direction (when the fit has two parameters or more) measured on chi-square itself (a profile of
/// the likelihood along the valley floor) instead of taken from J^T J. Returns it with
/// the number of parameter sets simulated for the profiles.
fn covariance(
    obj: &Objective,
    params: &[FitParam],
    z: &[f64],
    jac: &[Vec<f64>],
    cost: f64,
    s2: f64,
) -> (DMatrix<f64>, usize) {
    let p = params.len();
    let jtj = gram(jac);
    let eigen = SymmetricEigen::new(jtj);
    let largest = eigen.eigenvalues.amax();
    let to_si = |z: &[f64]| si_values(params, z);
    let mut curvature = eigen.eigenvalues.clone();
    let mut profiled = 0;
    let sloppiest = eigen.eigenvalues.imin();
    for k in 0..p {
        if p < 2 || (k != sloppiest && curvature[k] > SLOPPY * largest) {
            continue;
        }
        let v = eigen.eigenvectors.column(k);
        let sides: Vec<Vec<f64>> = [PROFILE_STEP, -PROFILE_STEP]
            .iter()
            .map(|t| (0..p).map(|i| (z[i] + t * v[i]).clamp(0.0, 1.0)).collect())
            .collect();
        profiled += sides.len();
        let rise: Vec<f64> = obj
            .residuals_many(
                params,
                &sides.iter().map(|zz| to_si(zz)).collect::<Vec<_>>(),
            )
            .into_iter()
            .zip(&sides)
            .filter_map(|(r, zz)| {
                let t2: f64 = zz.iter().zip(z).map(|(a, b)| (a - b) * (a - b)).sum();
                Some((chi2(&r?) - cost) / t2).filter(|_| t2 > 0.0)
            })
            .collect();
        // chi2 rises by lambda t^2 along a unit direction; flat or falling: undetermined
        curvature[k] = rise.iter().sum::<f64>() / rise.len().max(1) as f64;
    }
    let inverse = curvature.map(|c| if c > 0.0 { s2 / c } else { f64::INFINITY });
    let v = &eigen.eigenvectors;
    let cov = DMatrix::from_fn(p, p, |i, j| {
        (0..p)
            .map(|k| {
                let w = v[(i, k)] * v[(j, k)];
                if w == 0.0 {
                    0.0
                } else {
                    w * inverse[k]
                }
            })
            .sum::<f64>()
    });
    (cov, profiled)
}

#[allow(clippy::too_many_arguments)]
fn finish(
    obj: &Objective,
    params: &[FitParam],
    start: &[f64],
    z: &[f64],
    to_si: &dyn Fn(&[f64]) -> Vec<f64>,
    jac: &[Vec<f64>],
    cost: f64,
    chi2_before: f64,
    n: usize,
    iterations: usize,
    simulations: usize,
) -> Result<FitResult> {
    let p = params.len();
    let values = to_si(z);
    let s2 = cost / (n.saturating_sub(p).max(1)) as f64;
    let mut std = vec![f64::NAN; p];
    let mut correlation = vec![vec![f64::NAN; p]; p];
    let mut simulations = simulations;
    if jac.len() == p && p > 0 {
        let (cov, profiled) = covariance(obj, params, z, jac, cost, s2);
        simulations += profiled * obj.exps.len();
        for i in 0..p {
            // a parameter the data do not determine: its whole range
            let sd = cov[(i, i)].max(0.0).sqrt().min(1.0);
            std[i] = sd * params[i].slope(values[i]);
            for j in 0..p {
                correlation[i][j] = cov[(i, j)] / (cov[(i, i)] * cov[(j, j)]).sqrt();
            }
        }
    }
    let after = obj.comparison(params, &values).ok();
    Ok(FitResult {
        params: params.to_vec(),
        initial: start.to_vec(),
        values,
        std,
        correlation,
        chi2_before,
        chi2_after: cost,
        n_residuals: n,
        iterations,
        simulations,
        after,
    })
}
