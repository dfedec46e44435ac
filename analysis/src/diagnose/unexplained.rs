//! What a diagnosis leaves unexplained: the channels where its final model (the
//! verdict, else the calibration) is still clearly above the noise, and where in the
//! experiments that misfit is largest. A user then knows where the model is still wrong
//! although no effect of the catalog repairs it.

use crate::experiment::Experiment;
use crate::metrics::Comparison;
use crate::regions::{comparison_regions, RegionPolicy};
use serde::Serialize;

/// A channel is left unexplained when its residual is above this many noise variances
/// per sample (its RMS residual above twice the noise).
const ABOVE_NOISE: f64 = 4.0;
/// Places named per channel.
const PLACES: usize = 2;

/// One channel the final model still misses.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Unexplained {
    pub channel: String,
    /// Its chi-square per sample over every experiment (1: at the noise).
    pub dispersion: f64,
    /// The experiment where its NRMSE is largest, and that NRMSE.
    pub worst: (String, f64),
    /// Where its misfit is largest, in words.
    pub places: Vec<String>,
}

impl Unexplained {
    pub fn words(&self) -> String {
        let mut text = format!(
            "{}: residual {:.1}x its noise (RMS), NRMSE up to {:.2} % ({})",
            self.channel,
            self.dispersion.sqrt(),
            100.0 * self.worst.1,
            self.worst.0
        );
        for p in &self.places {
            text += "; ";
            text += p;
        }
        text
    }
}

/// The channels of `cmp` clearly above their noise, worst first.
pub fn unexplained(cmp: &Comparison, exps: &[Experiment], inports: &[String]) -> Vec<Unexplained> {
    let regions = comparison_regions(cmp, exps, inports, &RegionPolicy::default());
    let mut channels: Vec<&str> = Vec::new();
    for e in &cmp.experiments {
        for c in &e.channels {
            if !channels.contains(&c.channel.as_str()) {
                channels.push(&c.channel);
            }
        }
    }
    let mut out: Vec<Unexplained> = channels
        .into_iter()
        .filter_map(|name| {
            let fits = cmp
                .experiments
                .iter()
                .filter_map(|e| Some((e, e.channels.iter().find(|c| c.channel == name)?)));
            let (chi2, n) = fits
                .clone()
                .fold((0.0, 0), |(s, n), (_, c)| (s + c.chi2, n + c.n));
            let dispersion = chi2 / n.max(1) as f64;
            let (e, worst) = fits.max_by(|a, b| a.1.nrmse.total_cmp(&b.1.nrmse))?;
            (dispersion > ABOVE_NOISE).then(|| Unexplained {
                channel: name.to_string(),
                dispersion,
                worst: (e.name.clone(), worst.nrmse),
                places: regions
                    .iter()
                    .filter(|r| r.channel == name)
                    .take(PLACES)
                    .map(|r| r.text.clone())
                    .collect(),
            })
        })
        .collect();
    out.sort_by(|a, b| b.dispersion.total_cmp(&a.dispersion));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::Table;
    use crate::metrics::compare_trace;
    use crate::synth::Gaussian;
    use servoscope_engine::{Quantity, Trace};

    /// Two channels measured with noise 0.01; the model follows `a` to the noise and
    /// misses `b` by 0.3 between 1.0 and 1.2 s.
    fn comparison() -> (Comparison, Vec<Experiment>) {
        let time: Vec<f64> = (0..2000).map(|k| k as f64 * 1e-3).collect();
        let truth: Vec<f64> = time.iter().map(|t| (3.0 * t).sin()).collect();
        let mut rng = Gaussian::new(3);
        let mut noisy = || -> Vec<f64> { truth.iter().map(|v| v + 0.01 * rng.sample()).collect() };
        let measured = [("a".to_string(), noisy()), ("b".to_string(), noisy())];
        let exp = Experiment::new(
            "run",
            Table::from_si("run.csv", time.clone(), measured.into()),
        );
        let missed: Vec<f64> = time
            .iter()
            .zip(&truth)
            .map(|(t, v)| if (1.0..1.2).contains(t) { v + 0.3 } else { *v })
            .collect();
        let trace = Trace {
            time,
            names: vec!["a".into(), "b".into()],
            quantities: vec![Quantity::Position; 2],
            values: vec![truth.clone(), missed],
            ..Default::default()
        };
        let fit = compare_trace(&exp, &trace, None);
        let cmp = Comparison {
            error: fit.error(),
            chi2: fit.channels.iter().map(|c| c.chi2).sum(),
            n: fit.channels.iter().map(|c| c.n).sum(),
            experiments: vec![fit],
        };
        (cmp, vec![exp])
    }

    #[test]
    fn only_the_channel_above_its_noise_is_left_and_its_place_is_named() {
        let (cmp, exps) = comparison();
        let left = unexplained(&cmp, &exps, &[]);
        assert_eq!(left.len(), 1, "{left:#?}");
        let b = &left[0];
        assert_eq!(b.channel, "b");
        // 0.3 over a tenth of the record against a noise of 0.01: chi2/N about 90.
        assert!((60.0..120.0).contains(&b.dispersion), "{b:?}");
        assert_eq!(b.worst.0, "run");
        assert!(!b.places.is_empty(), "{b:?}");
        assert!(b.places[0].starts_with("b error"), "{:?}", b.places);
        assert!(
            b.places[0].contains("in 1.00-1.20 s of run"),
            "{:?}",
            b.places
        );
        assert!(b.words().starts_with("b: residual 9."), "{}", b.words());
    }
}
