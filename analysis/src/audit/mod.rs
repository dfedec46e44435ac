//! The data audit: before any tuning, the measurements are checked against what the
//! model's sensors and geometry imply, and what does not fit is said in words.
//!
//! - [`time_base`]: each record's sample period, its jitter and its gaps.
//! - [`quantum`]: the step each measured channel moves in, against the model's sensor.
//! - [`flow_balance`]: volume continuity. A measured shaft speed against the measured
//!   rod velocity, per direction of motion, in the data and in the model's own
//!   simulation of the same experiment: a sensor scale error or a wrong area shows here
//!   long before a fit would absorb it into some physical parameter.

pub mod flow_balance;
pub mod quantum;
pub mod time_base;

use crate::experiment::{run_experiment, Experiment};
use rayon::prelude::*;
use serde::Serialize;
use servoscope_engine::diagram::Simulation;
use servoscope_engine::expr::Scope;
use servoscope_engine::{Model, Registry, Result};

/// What the audit checked and what it found.
#[derive(Clone, Debug, Serialize)]
pub struct Audit {
    pub findings: Vec<Finding>,
}

/// One statement of the audit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Finding {
    pub check: Check,
    /// What it is about: an experiment, a channel, or a pair of channels.
    pub subject: String,
    /// Whether data and model agree here.
    pub consistent: bool,
    pub text: String,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Check {
    TimeBase,
    Quantisation,
    FlowBalance,
}

impl Check {
    pub fn title(self) -> &'static str {
        match self {
            Check::TimeBase => "time base",
            Check::Quantisation => "quantisation",
            Check::FlowBalance => "flow balance",
        }
    }
}

impl Audit {
    /// The findings that say data and model disagree.
    pub fn inconsistent(&self) -> impl Iterator<Item = &Finding> {
        self.findings.iter().filter(|f| !f.consistent)
    }
}

/// Audits `exps` against `model` (with `overrides`, SI). The flow balance simulates each
/// experiment once.
pub fn audit(
    model: &Model,
    registry: &Registry,
    overrides: &Scope,
    exps: &[Experiment],
    sim: &Simulation,
) -> Result<Audit> {
    let mut findings: Vec<Finding> = exps.iter().map(time_base::check).collect();
    let scope = model.parameters(overrides)?;
    findings.extend(quantum::check(&model.diagram, &scope, exps));
    let traces = exps
        .par_iter()
        .map(|e| run_experiment(model, registry, overrides, e, sim))
        .collect::<Result<Vec<_>>>()?;
    findings.extend(flow_balance::check(&model.diagram, &scope, exps, &traces));
    Ok(Audit { findings })
}
