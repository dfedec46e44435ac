//! The tests a candidate must pass to be named as the missing effect, and the verdict.

use super::{below_meaningful, departure, Candidate, Confidence, NoiseFloor, Stage};
use crate::fit::FitParam;
use crate::metrics::{ChannelFit, Comparison};
use serde::Serialize;
use servoscope_engine::effect::{Effect, Size};

/// Standard errors by which an effect parameter must depart from its neutral value.
const DEPARTURE: f64 = 3.0;

/// Normalised distance from a bound below which a parameter counts as at the bound.
const AT_BOUND: f64 = 1e-3;

/// The outcome of each test of a candidate.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Tests {
    /// Its penalised gain over the best baseline (calibrated, or re-calibrated from the
    /// candidate's own values) is positive.
    pub gain: bool,
    /// Its held-out gain is positive (None: not cross-validated).
    pub held_out: Option<bool>,
    /// Standard errors by which its parameters depart from the effect's neutral value
    /// (the largest over its parameters).
    pub departure: f64,
    /// The channels it repairs clearly (experiment and channel).
    pub repairs: Vec<String>,
    /// When its size means nothing physical: what it is instead, in words.
    pub below_physical: Option<String>,
    /// A parameter that ends at a bound of its range (not at its neutral value).
    pub at_bound: Option<String>,
}

impl Tests {
    /// Every test but the bound passed (`cross_validated`: whether held-out gains exist).
    fn passed_but_bound(&self, cross_validated: bool) -> bool {
        self.gain
            && self.held_out.unwrap_or(!cross_validated)
            && self.departure >= DEPARTURE
            && !self.repairs.is_empty()
            && self.below_physical.is_none()
    }

    /// The first test that failed, in words.
    fn failure(&self, cross_validated: bool) -> String {
        if !self.gain {
            "gains less than its added parameters cost".into()
        } else if !self.held_out.unwrap_or(!cross_validated) {
            "does not predict the held-out experiments better".into()
        } else if self.departure < DEPARTURE {
            format!(
                "is within {:.1} standard errors of no effect at all",
                self.departure
            )
        } else if self.repairs.is_empty() {
            "repairs no channel clearly".into()
        } else if let Some(what) = &self.below_physical {
            format!("is {what}")
        } else if let Some(p) = &self.at_bound {
            format!("ends with {p} at the bound of its range")
        } else {
            "passes".into()
        }
    }
}

/// The verdict of a diagnosis.
#[derive(Clone, Debug)]
pub struct Verdict {
    pub effect: Option<String>,
    pub summary: String,
    pub confidence: Option<Confidence>,
}

impl Verdict {
    /// Runs the tests on every candidate, marks the significant ones, orders them
    /// (significant first, then by gain) and names the verdict.
    pub fn judge(
        candidates: &mut [Candidate],
        calibrated: &Stage,
        catalog: &[Effect],
        sample_period: f64,
        floor: &NoiseFloor,
        cross_validated: bool,
    ) -> Verdict {
        for c in candidates.iter_mut() {
            if let Some(e) = catalog.iter().find(|e| e.id == c.effect) {
                c.tests = tests(c, e, calibrated, sample_period);
            }
            c.evidence = evidence(c);
        }
        let best_other = |c: &Candidate, all: &[Candidate]| {
            all.iter()
                .filter(|o| o.effect != c.effect)
                .map(|o| o.bic_gain)
                .fold(0.0f64, f64::max)
        };
        let significant: Vec<bool> = candidates
            .iter()
            .map(|c| {
                c.tests.passed_but_bound(cross_validated)
                    // at a bound, only a clear win: more than twice any other effect's gain
                    && (c.tests.at_bound.is_none()
                        || c.bic_gain > 2.0 * best_other(c, candidates))
            })
            .collect();
        for (c, s) in candidates.iter_mut().zip(significant) {
            c.significant = s;
        }
        candidates.sort_by(|a, b| {
            (b.significant, b.bic_gain)
                .partial_cmp(&(a.significant, a.bic_gain))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        match candidates.first().filter(|c| c.significant) {
            Some(best) => {
                let runner = candidates[1..].iter().find(|o| o.effect != best.effect);
                let confidence = Confidence {
                    over_none: best.bic_gain,
                    runner_up: runner.map(|r| format!("{} on {}", r.effect, r.block)),
                    over_runner_up: runner.map(|r| best.bic_gain - r.bic_gain.max(0.0)),
                };
                Verdict {
                    effect: Some(best.effect.clone()),
                    summary: verdict_words(best, &confidence),
                    confidence: Some(confidence),
                }
            }
            None => Verdict {
                effect: None,
                summary: none_words(candidates.first(), floor, cross_validated),
                confidence: None,
            },
        }
    }
}

fn tests(c: &Candidate, e: &Effect, calibrated: &Stage, sample_period: f64) -> Tests {
    let names = e.param_names(&c.block);
    let fitted = |j: usize| c.params.get(&names[j]).copied();
    let departure = (0..e.params.len())
        .filter_map(|j| {
            let (v, s) = fitted(j)?;
            departure(&e.params[j], v, s)
        })
        .fold(0.0f64, f64::max);
    let sized: Vec<usize> = (0..e.params.len())
        .filter(|&j| e.params[j].meaningful != Size::Any && e.params[j].neutral.is_some())
        .collect();
    let below_physical = (!sized.is_empty()
        && sized.iter().all(|&j| {
            fitted(j).is_some_and(|(v, _)| below_meaningful(&e.params[j], v, sample_period))
        }))
    .then(|| {
        let j = sized[0];
        let (v, _) = fitted(j).unwrap_or_default();
        sub_physical_words(e, j, v, sample_period)
    });
    let at_bound = (0..e.params.len()).find_map(|j| {
        let (v, _) = fitted(j)?;
        let p = &e.params[j];
        let z = FitParam::new(&names[j], p.lo, p.hi).coordinate(v);
        let at_neutral = p
            .neutral
            .is_some_and(|n| (v - n).abs() <= AT_BOUND * (p.hi - p.lo));
        (!(AT_BOUND..=1.0 - AT_BOUND).contains(&z) && !at_neutral).then(|| {
            format!("{} = {v:.4e} {}", names[j], p.unit)
                .trim_end()
                .to_string()
        })
    });
    Tests {
        gain: c.bic_gain > 0.0,
        held_out: c.cv_gain.map(|g| g > 0.0),
        departure,
        repairs: repairs(c.comparison.as_ref(), calibrated.comparison.as_ref()),
        below_physical,
        at_bound,
    }
}

/// What a parameter below its meaningful size is instead.
fn sub_physical_words(e: &Effect, j: usize, value: f64, sample_period: f64) -> String {
    let p = &e.params[j];
    match p.meaningful {
        Size::SamplePeriods(_) => format!(
            "a sub-sample timing difference ({:.3} ms at {:.0} Hz sampling), not a {}",
            1e3 * value,
            1.0 / sample_period,
            e.id.replace('_', " ")
        ),
        size => format!(
            "{} = {value:.3e} {}, below the {:.1e} {} that means something physical",
            p.name,
            p.unit,
            size.threshold(sample_period),
            p.unit
        ),
    }
}

/// The channels a candidate repairs clearly: misfit beyond their noise before, and the
/// candidate removes a third of their chi-square or half of their excess over the noise.
fn repairs(after: Option<&Comparison>, before: Option<&Comparison>) -> Vec<String> {
    let (Some(after), Some(before)) = (after, before) else {
        return Vec::new();
    };
    let mut fixes: Vec<(f64, String)> = Vec::new();
    for (ea, eb) in after.experiments.iter().zip(&before.experiments) {
        for (ca, cb) in ea.channels.iter().zip(&eb.channels) {
            if repaired(ca, cb) {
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
    fixes.into_iter().map(|f| f.1).collect()
}

fn repaired(after: &ChannelFit, before: &ChannelFit) -> bool {
    let n = before.n.max(1) as f64;
    let (was, is) = (before.chi2 / n, after.chi2 / n);
    // beyond the scatter of a channel at its noise (5 sigma of chi2/n)
    let misfit = was > 1.0 + 5.0 * (2.0 / n).sqrt();
    misfit && (is < 2.0 / 3.0 * was || was - is > 0.5 * (was - 1.0))
}

/// Which experiments and channels the candidate repairs, with its parameters.
fn evidence(c: &Candidate) -> String {
    let repairs = if c.tests.repairs.is_empty() {
        "repairs no channel clearly".to_string()
    } else {
        let first: Vec<&str> = c.tests.repairs.iter().take(4).map(|s| s.as_str()).collect();
        format!("repairs {}", first.join(", "))
    };
    let params: Vec<String> = c
        .params
        .iter()
        .map(|(k, (v, s))| format!("{k} = {v:.4e} +- {s:.2e}"))
        .collect();
    let mut text = format!("{repairs}; {}", params.join(", "));
    if let Some(what) = &c.tests.below_physical {
        text.push_str(&format!("; {what}"));
    }
    if let Some(p) = &c.tests.at_bound {
        text.push_str(&format!("; {p} at its bound"));
    }
    text
}

fn verdict_words(best: &Candidate, k: &Confidence) -> String {
    let mut s = format!(
        "{} on {} is missing; with it the error falls to {:.3} % ({}). Margin over none: \
         {:.1} ({})",
        best.effect,
        best.block,
        100.0 * best.error,
        best.tests
            .repairs
            .first()
            .map_or("no single channel", |r| r.as_str()),
        k.over_none,
        Confidence::strength(k.over_none)
    );
    if let (Some(r), Some(m)) = (&k.runner_up, k.over_runner_up) {
        s.push_str(&format!(
            ", over the runner-up {r}: {m:.1} ({})",
            Confidence::strength(m)
        ));
    }
    s
}

fn none_words(best: Option<&Candidate>, floor: &NoiseFloor, cross_validated: bool) -> String {
    let Some(c) = best else {
        return format!(
            "{}; no catalogued effect applies to this model",
            floor.words()
        );
    };
    format!(
        "no catalogued effect is missing clearly: the best candidate, {} on {}, {}; {}, so \
         what is missing may lie outside the catalog",
        c.effect,
        c.block,
        c.tests.failure(cross_validated),
        floor.words()
    )
}
