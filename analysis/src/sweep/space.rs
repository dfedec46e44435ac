//! The parameter values of a sweep: a grid (`beta=0.8e9..1.4e9:7,M=18..24:4`) or Monte
//! Carlo samples (`beta=normal(1.2e9,5%)`, `Cd=uniform(0.6,0.7)`).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, Uniform};
use servoscope_engine::error::{Error, Result};
use servoscope_engine::expr::{eval, Scope};

/// The names and, per run, the values of a grid: every combination of the axes, the
/// last axis varying fastest. `text` is `NAME=LO..HI:N` axes, comma separated.
pub fn grid(text: &str) -> Result<(Vec<String>, Vec<Vec<f64>>)> {
    let mut names = Vec::new();
    let mut axes: Vec<Vec<f64>> = Vec::new();
    for axis in text.split(',').map(str::trim).filter(|a| !a.is_empty()) {
        let bad = |why: &str| Error::Usage(format!("--grid '{axis}': {why} (NAME=LO..HI:N)"));
        let (name, range) = axis.split_once('=').ok_or_else(|| bad("no '='"))?;
        let (range, n) = range.rsplit_once(':').ok_or_else(|| bad("no ':N'"))?;
        let (lo, hi) = range.split_once("..").ok_or_else(|| bad("no 'LO..HI'"))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| bad("N is not a whole number"))?;
        let (lo, hi) = (
            number(lo).map_err(|e| bad(&e))?,
            number(hi).map_err(|e| bad(&e))?,
        );
        if n == 0 || (n == 1 && lo != hi) {
            return Err(bad("N must be at least 1, and 1 only where LO = HI"));
        }
        let step = if n > 1 {
            (hi - lo) / (n - 1) as f64
        } else {
            0.0
        };
        names.push(name.trim().to_string());
        axes.push((0..n).map(|k| lo + step * k as f64).collect());
    }
    if names.is_empty() {
        return Err(Error::Usage("--grid names no axis (NAME=LO..HI:N)".into()));
    }
    let mut runs = vec![Vec::new()];
    for axis in &axes {
        runs = runs
            .into_iter()
            .flat_map(|head| {
                axis.iter().map(move |v| {
                    let mut run = head.clone();
                    run.push(*v);
                    run
                })
            })
            .collect();
    }
    Ok((names, runs))
}

/// A parameter's distribution in a Monte Carlo study.
#[derive(Clone, Debug, PartialEq)]
pub enum Dist {
    /// Mean and standard deviation.
    Normal(f64, f64),
    /// Lower and upper bound.
    Uniform(f64, f64),
}

impl Dist {
    /// `NAME=normal(MEAN,SD)` (SD may be `5%` of the mean) or `NAME=uniform(LO,HI)`.
    pub fn parse(text: &str) -> Result<(String, Dist)> {
        let bad = |why: &str| {
            Error::Usage(format!(
                "--dist '{text}': {why} (NAME=normal(MEAN,SD) or NAME=uniform(LO,HI))"
            ))
        };
        let (name, law) = text.split_once('=').ok_or_else(|| bad("no '='"))?;
        let law = law.trim();
        let open = law.find('(').ok_or_else(|| bad("no '('"))?;
        let args = law[open + 1..]
            .strip_suffix(')')
            .ok_or_else(|| bad("no closing ')'"))?;
        let (a, b) = args
            .split_once(',')
            .ok_or_else(|| bad("needs two values"))?;
        let a = number(a).map_err(|e| bad(&e))?;
        let dist = match &law[..open] {
            "normal" => {
                let sd = match b.trim().strip_suffix('%') {
                    Some(pct) => number(pct).map_err(|e| bad(&e))? / 100.0 * a.abs(),
                    None => number(b).map_err(|e| bad(&e))?,
                };
                if !(sd >= 0.0 && sd.is_finite()) {
                    return Err(bad("SD must be >= 0"));
                }
                Dist::Normal(a, sd)
            }
            "uniform" => {
                let hi = number(b).map_err(|e| bad(&e))?;
                if hi < a {
                    return Err(bad("HI must be >= LO"));
                }
                Dist::Uniform(a, hi)
            }
            other => return Err(bad(&format!("unknown law '{other}'"))),
        };
        Ok((name.trim().to_string(), dist))
    }

    fn sample(&self, rng: &mut ChaCha8Rng) -> f64 {
        match *self {
            Dist::Normal(mean, sd) => Normal::new(mean, sd).map_or(mean, |d| d.sample(rng)),
            Dist::Uniform(lo, hi) => Uniform::new_inclusive(lo, hi).map_or(lo, |d| d.sample(rng)),
        }
    }
}

/// `n` Monte Carlo runs: run `i` draws its values, in the order of `dists`, from its own
/// ChaCha8 stream `i` of `seed`, so it does not depend on which runs come before it.
pub fn samples(n: usize, seed: u64, dists: &[(String, Dist)]) -> Vec<Vec<f64>> {
    (0..n)
        .map(|i| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(i as u64);
            dists.iter().map(|(_, d)| d.sample(&mut rng)).collect()
        })
        .collect()
}

fn number(text: &str) -> std::result::Result<f64, String> {
    let v = eval(text, &Scope::new())?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("'{}' is not a finite number", text.trim()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grid_is_every_combination_the_last_axis_fastest() {
        let (names, runs) = grid("beta=0.8e9..1.4e9:7, M=18..24:4").unwrap();
        assert_eq!(names, ["beta", "M"]);
        assert_eq!(runs.len(), 28);
        assert_eq!(runs[0], [0.8e9, 18.0]);
        assert_eq!(runs[1], [0.8e9, 20.0]);
        assert!((runs[27][0] - 1.4e9).abs() < 1.0 && runs[27][1] == 24.0);
        assert!(grid("beta=1..2")
            .unwrap_err()
            .to_string()
            .contains("no ':N'"));
        assert!(grid("beta=1..2:1").is_err());
    }

    #[test]
    fn samples_depend_on_their_index_only_and_follow_their_law() {
        let dists = vec![
            Dist::parse("beta=normal(1.2e9,5%)").unwrap(),
            Dist::parse("Cd=uniform(0.6,0.7)").unwrap(),
        ];
        assert_eq!(dists[0].1, Dist::Normal(1.2e9, 0.06e9));
        let all = samples(2000, 1, &dists);
        assert_eq!(
            samples(10, 1, &dists)[..],
            all[..10],
            "a prefix is the same runs"
        );
        assert_ne!(samples(10, 2, &dists), all[..10]);
        let n = all.len() as f64;
        let mean = all.iter().map(|r| r[0]).sum::<f64>() / n;
        let sd = (all.iter().map(|r| (r[0] - mean).powi(2)).sum::<f64>() / n).sqrt();
        // Standard errors: 0.06e9/sqrt(2000) = 1.3e6 for the mean, 2 % for the SD.
        assert!((mean - 1.2e9).abs() < 4e6, "{mean}");
        assert!((sd / 0.06e9 - 1.0).abs() < 0.07, "{sd}");
        assert!(all.iter().all(|r| (0.6..=0.7).contains(&r[1])));
        assert!(Dist::parse("x=poisson(1,2)").is_err());
    }
}
