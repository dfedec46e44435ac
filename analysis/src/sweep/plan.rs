//! A sweep's plan: the model, the swept parameters and each run's values, the data and
//! the solver settings. Written once as JSON, then run whole or shard by shard.

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use servoscope_engine::atomic_file::atomic_write;
use servoscope_engine::error::{Error, Result};
use std::ops::Range;
use std::path::{Path, PathBuf};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    pub model: PathBuf,
    /// The swept parameters, in the table's column order.
    pub parameters: Vec<String>,
    /// Each run's values, in the order of `parameters`.
    pub runs: Vec<Vec<f64>>,
    /// Parameter values every run shares (SI).
    #[serde(default)]
    pub set: IndexMap<String, f64>,
    /// Measured CSV files and a suite that drive the inputs (none: the inports' defaults).
    #[serde(default)]
    pub data: Vec<PathBuf>,
    #[serde(default)]
    pub suite: Option<PathBuf>,
    /// `NAME=COLUMN[:UNIT]` bindings of the data's columns.
    #[serde(default)]
    pub maps: Vec<String>,
    /// Experiment name patterns to keep from the suite.
    #[serde(default)]
    pub select: Vec<String>,
    /// End time without data (default: the model's).
    #[serde(default)]
    pub t_end: Option<f64>,
    #[serde(default)]
    pub solver: Option<String>,
    #[serde(default)]
    pub dt: Option<f64>,
    #[serde(default)]
    pub rtol: Option<f64>,
}

impl Plan {
    pub fn load(path: &Path) -> Result<Plan> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::Load(format!("{}: cannot read: {e}", path.display())))?;
        let plan: Plan = serde_json::from_str(&text)
            .map_err(|e| Error::Load(format!("{}: not a sweep plan: {e}", path.display())))?;
        if let Some(i) = plan
            .runs
            .iter()
            .position(|r| r.len() != plan.parameters.len())
        {
            return Err(Error::Load(format!(
                "{}: run {i} has {} values for {} parameters",
                path.display(),
                plan.runs[i].len(),
                plan.parameters.len()
            )));
        }
        Ok(plan)
    }

    /// Writes the plan as JSON, atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| Error::Usage(format!("cannot write the plan: {e}")))?;
        atomic_write(path, text.as_bytes())
    }
}

/// Shard `index` of `count` (0 <= index < count).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// `I/N`, with I counted from 0.
    pub fn parse(text: &str) -> Result<Shard> {
        let bad = || Error::Usage(format!("--shard '{text}': expected I/N with 0 <= I < N"));
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        Shard::new(index, count).ok_or_else(bad)
    }

    pub fn new(index: usize, count: usize) -> Option<Shard> {
        (index < count).then_some(Shard { index, count })
    }

    /// The shard a scheduler gave this task: Slurm's array task (ID with COUNT, or with
    /// MIN and MAX), or Kubernetes' indexed job (JOB_COMPLETION_INDEX, with `count`).
    /// `None` outside a job array.
    pub fn from_env(
        var: impl Fn(&str) -> Option<String>,
        count: Option<usize>,
    ) -> Result<Option<Shard>> {
        let num = |name: &str| -> Result<Option<usize>> {
            var(name)
                .map(|v| {
                    v.trim()
                        .parse::<usize>()
                        .map_err(|_| Error::Usage(format!("{name}='{v}' is not a whole number")))
                })
                .transpose()
        };
        let (index, n) = if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            match (
                num("SLURM_ARRAY_TASK_COUNT")?,
                num("SLURM_ARRAY_TASK_MIN")?,
                num("SLURM_ARRAY_TASK_MAX")?,
            ) {
                (_, Some(min), Some(max)) if min <= id && id <= max => (id - min, max - min + 1),
                (Some(n), _, _) => (id, n),
                _ => return Err(Error::Usage(
                    "SLURM_ARRAY_TASK_ID is set but neither SLURM_ARRAY_TASK_COUNT nor MIN and MAX"
                        .into(),
                )),
            }
        } else if let Some(id) = num("JOB_COMPLETION_INDEX")? {
            let n = count.ok_or_else(|| {
                Error::Usage(
                    "JOB_COMPLETION_INDEX is set: give the number of shards with --shards N".into(),
                )
            })?;
            (id, n)
        } else {
            return Ok(None);
        };
        Shard::new(index, n)
            .map(Some)
            .ok_or_else(|| Error::Usage(format!("shard {index} of {n} does not exist")))
    }

    /// This shard's runs of `n`: a contiguous slice, the slices covering 0..n in order.
    pub fn runs(&self, n: usize) -> Range<usize> {
        self.index * n / self.count..(self.index + 1) * n / self.count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_every_run_once_in_order() {
        for count in [1, 2, 7, 40] {
            let mut next = 0;
            for index in 0..count {
                let r = Shard { index, count }.runs(23);
                assert_eq!(r.start, next);
                next = r.end;
            }
            assert_eq!(next, 23);
        }
        assert_eq!(Shard::parse("2/7").unwrap(), Shard { index: 2, count: 7 });
        assert!(Shard::parse("7/7").is_err());
    }

    #[test]
    fn the_scheduler_names_the_shard() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                pairs
                    .iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| v.to_string())
            }
        };
        let slurm = env(&[
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert_eq!(Shard::from_env(slurm, None).unwrap(), Shard::new(3, 4));
        let min_max = env(&[
            ("SLURM_ARRAY_TASK_ID", "6"),
            ("SLURM_ARRAY_TASK_MIN", "5"),
            ("SLURM_ARRAY_TASK_MAX", "8"),
        ]);
        assert_eq!(Shard::from_env(min_max, None).unwrap(), Shard::new(1, 4));
        let k8s = env(&[("JOB_COMPLETION_INDEX", "1")]);
        assert_eq!(Shard::from_env(k8s, Some(2)).unwrap(), Shard::new(1, 2));
        assert!(Shard::from_env(env(&[("JOB_COMPLETION_INDEX", "1")]), None).is_err());
        assert_eq!(Shard::from_env(env(&[]), None).unwrap(), None);
    }
}
