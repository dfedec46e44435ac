//! Shards of a planned job: a deterministic, contiguous slice of its items per task,
//! given on the command line or by the scheduler's job array.

use servoscope_engine::error::{Error, Result};
use std::ops::Range;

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

/// The items 0..n of a sharded job, each exactly once, in order, from the parts (each
/// with its name for the messages, and its items with their indices). `describe` names
/// item i in an error.
pub fn assemble<T>(
    n: usize,
    parts: Vec<(String, Vec<(usize, T)>)>,
    describe: impl Fn(usize) -> String,
) -> Result<Vec<T>> {
    let mut slots: Vec<Option<(String, T)>> = (0..n).map(|_| None).collect();
    for (name, items) in parts {
        for (i, item) in items {
            match slots.get(i) {
                None => {
                    return Err(Error::Usage(format!(
                        "{name}: item {i} is not in the plan (it has {n})"
                    )))
                }
                Some(Some((first, _))) => {
                    return Err(Error::Usage(format!(
                        "{} is in both {first} and {name}",
                        describe(i)
                    )))
                }
                Some(None) => slots[i] = Some((name.clone(), item)),
            }
        }
    }
    let missing: Vec<String> = (0..n)
        .filter(|&i| slots[i].is_none())
        .map(&describe)
        .collect();
    if !missing.is_empty() {
        return Err(Error::Usage(format!(
            "{} of {n} are in no part: {}{}",
            missing.len(),
            missing
                .iter()
                .take(8)
                .cloned()
                .collect::<Vec<_>>()
                .join(", "),
            if missing.len() > 8 { ", ..." } else { "" }
        )));
    }
    Ok(slots.into_iter().flatten().map(|(_, item)| item).collect())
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
