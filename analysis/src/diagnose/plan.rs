//! A diagnosis split for a fan-out. The plan holds what every candidate starts from (the
//! baseline, the calibration) and the candidates to screen; each shard screens a slice
//! of them into a part; the merge checks that every candidate is there exactly once and
//! concludes. Numbers travel as [`Real`], so a merged diagnosis is the unsharded one.

use super::Stage;
use crate::inputs::Inputs;
use crate::io::{read_json, write_json, Real};
use crate::metrics::Comparison;
use crate::shard::assemble;
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use servoscope_engine::error::{Error, Result};
use servoscope_engine::expr::Scope;
use std::path::Path;

/// The figures of one fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fitted {
    pub error: Real,
    pub chi2: Real,
    /// The fitted parameters in fit order: name, value and 1-sigma.
    pub params: Vec<(String, Real, Real)>,
    #[serde(default)]
    pub valleys: Vec<String>,
}

impl Fitted {
    pub fn of(stage: &Stage) -> Fitted {
        Fitted {
            error: Real(stage.error),
            chi2: Real(stage.chi2),
            params: stage
                .params
                .iter()
                .map(|(k, (v, s))| (k.clone(), Real(*v), Real(*s)))
                .collect(),
            valleys: stage.valleys.clone(),
        }
    }

    pub fn stage(&self, comparison: Option<Comparison>) -> Stage {
        Stage {
            error: self.error.0,
            chi2: self.chi2.0,
            params: self
                .params
                .iter()
                .map(|(k, v, s)| (k.clone(), (v.0, s.0)))
                .collect::<IndexMap<_, _>>(),
            valleys: self.valleys.clone(),
            comparison,
        }
    }

    /// The fitted values, as overrides.
    pub fn scope(&self) -> Scope {
        self.params
            .iter()
            .map(|(k, v, _)| (k.clone(), v.0))
            .collect()
    }
}

/// One candidate: an effect on a block.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Job {
    pub effect: String,
    pub block: String,
}

/// A diagnosis up to its fan-out.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Prepared {
    pub baseline: Fitted,
    pub calibrated: Fitted,
    pub n_residuals: usize,
    /// The candidates to screen: none when the calibration reaches the noise floor.
    pub jobs: Vec<Job>,
    /// The comparisons of the baseline and the calibration, where this process made them
    /// (a merge recomputes them).
    #[serde(skip)]
    pub(super) comparisons: Option<(Comparison, Comparison)>,
}

/// One screened candidate: its fitted effect parameters, or none when the fit failed.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Screened {
    /// Its index in the plan's jobs.
    pub job: usize,
    pub effect: String,
    pub block: String,
    pub fit: Option<Fitted>,
    /// The same fitted on the nominal model, where the effect moves it towards the data.
    #[serde(default)]
    pub nominal: Option<Fitted>,
    #[serde(skip)]
    pub(super) comparison: Option<Comparison>,
}

/// A planned diagnosis: what to read, which effects to try, and the prepared phases.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiagnosisPlan {
    pub inputs: Inputs,
    /// Only these effect ids (empty: the whole catalog).
    #[serde(default)]
    pub only: Vec<String>,
    pub prepared: Prepared,
}

/// The candidates one shard screened.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Part {
    /// The plan's calibrated chi-square: a part of another plan does not merge.
    pub calibrated_chi2: Real,
    pub screened: Vec<Screened>,
}

impl DiagnosisPlan {
    pub fn load(path: &Path) -> Result<DiagnosisPlan> {
        read_json(path, "a diagnosis plan")
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        write_json(path, self)
    }
}

impl Part {
    pub fn load(path: &Path) -> Result<Part> {
        read_json(path, "a diagnosis part")
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        write_json(path, self)
    }
}

/// Every job of `prepared` screened exactly once, in job order, from the parts (each
/// with its name for the messages).
pub fn gather(prepared: &Prepared, parts: Vec<(String, Part)>) -> Result<Vec<Screened>> {
    let mut items = Vec::new();
    for (name, part) in parts {
        if part.calibrated_chi2.0.to_bits() != prepared.calibrated.chi2.0.to_bits() {
            return Err(Error::Usage(format!(
                "{name}: screened for another plan (its calibration differs)"
            )));
        }
        if let Some(s) = part.screened.iter().find(|s| {
            prepared.jobs.get(s.job)
                != Some(&Job {
                    effect: s.effect.clone(),
                    block: s.block.clone(),
                })
        }) {
            return Err(Error::Usage(format!(
                "{name}: candidate {} ({} on {}) is not the plan's",
                s.job, s.effect, s.block
            )));
        }
        items.push((
            name,
            part.screened.into_iter().map(|s| (s.job, s)).collect(),
        ));
    }
    let jobs = &prepared.jobs;
    assemble(jobs.len(), items, |j| {
        format!("candidate {j} ({} on {})", jobs[j].effect, jobs[j].block)
    })
}
