//! Volume continuity: the measured shaft speed of a pump against the measured rod
//! velocity, per direction of motion.
//!
//! In steady motion a pump that fills a chamber of area `A` at rod speed `v` turns at
//! `omega = A v / (D eta_v)`. The ratio `|omega| / |v|` is measured, and the model's own
//! simulation of the same experiment gives it as the model's displacement, areas and
//! leakage imply. Their quotient `k` per direction says what fits:
//! - `k = 1` in both directions: the data balance as the model does;
//! - one `k != 1` in both: a scale error (of the speed sensor, the position sensor, or
//!   the displacement);
//! - a `k` in one direction only: the area the pump fills in that direction (for the
//!   rod side, the rod diameter it implies is given).
//!
//! Over experiments at different loads, a `k` that grows with the chamber pressure is
//! leakage the model lacks: `dk/dp` times the filled flow `A v` over `k`.

use super::time_base::TimeBase;
use super::{Check, Finding};
use crate::experiment::Experiment;
use serde::Serialize;
use servoscope_engine::diagram::Diagram;
use servoscope_engine::expr::Scope;
use servoscope_engine::{Params, Quantity, Trace};
use std::f64::consts::PI;

/// Data and model balance alike within this fraction.
const TOLERANCE: f64 = 0.03;
/// Half-width of the centred difference that gives the rod velocity (s).
const WINDOW: f64 = 0.02;
/// Steady motion: at least this fraction of the record's top speed ...
const MOVING: f64 = 0.25;
/// ... with the velocities of the two half-windows within this fraction of each other.
const STEADY: f64 = 0.1;
/// Fewer steady samples than this in a direction say nothing.
const MIN_SAMPLES: usize = 50;
/// A trend with pressure needs experiments this far apart in pressure (Pa) ...
const TREND_SPAN: f64 = 5e5;
/// ... and a slope of this many standard errors.
const TREND_T: f64 = 3.0;
/// ... and a change of at least this much over the span.
const TREND_MIN: f64 = 0.01;
/// A point is off a trend line beyond this many median absolute residuals.
const OUTLIER: f64 = 5.0;

/// Median `|omega| / |v|` of one direction's steady motion, the sign of the measured
/// `omega / v` there, its mean `|v|` and the highest mean of the given pressures.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Ratio {
    pub value: f64,
    pub samples: usize,
    pub sign: f64,
    pub speed: f64,
    pub pressure: Option<f64>,
}

/// The steady-motion ratios of one record: (extension, retraction), `x` rising first.
/// `pressures` are the record's pressure channels.
pub fn ratios(
    time: &[f64],
    x: &[f64],
    omega: &[f64],
    pressures: &[&[f64]],
) -> (Option<Ratio>, Option<Ratio>) {
    let n = time.len().min(x.len()).min(omega.len());
    // The median step: a gap in the record does not stretch the window.
    let Some(period) = TimeBase::of(&time[..n]).map(|t| t.period) else {
        return (None, None);
    };
    let w = ((WINDOW / period).round() as usize).max(2);
    if n <= 2 * w {
        return (None, None);
    }
    let slope = |a: usize, b: usize| (x[b] - x[a]) / (time[b] - time[a]);
    let v: Vec<(usize, f64, f64, f64)> = (w..n - w)
        .map(|i| (i, slope(i - w, i + w), slope(i - w, i), slope(i, i + w)))
        .collect();
    let top = v.iter().fold(0.0f64, |m, s| m.max(s.1.abs()));
    let mut ext = Vec::new();
    let mut ret = Vec::new();
    for &(i, vi, left, right) in &v {
        let steady = vi.abs() >= MOVING * top && (left - right).abs() <= STEADY * vi.abs();
        if steady && top > 0.0 && omega[i] != 0.0 {
            if vi > 0.0 { &mut ext } else { &mut ret }.push((i, vi));
        }
    }
    let of = |steady: Vec<(usize, f64)>| median(&steady, omega, pressures);
    (of(ext), of(ret))
}

/// The ratio of the steady samples `(index, velocity)`.
fn median(steady: &[(usize, f64)], omega: &[f64], pressures: &[&[f64]]) -> Option<Ratio> {
    if steady.len() < MIN_SAMPLES {
        return None;
    }
    let n = steady.len() as f64;
    let positive = steady.iter().filter(|(i, v)| omega[*i] / v > 0.0).count();
    let mut m: Vec<f64> = steady.iter().map(|(i, v)| (omega[*i] / v).abs()).collect();
    m.sort_by(f64::total_cmp);
    let mean_of = |p: &[f64]| steady.iter().map(|(i, _)| p[*i]).sum::<f64>() / n;
    Some(Ratio {
        value: m[m.len() / 2],
        samples: m.len(),
        sign: if 2 * positive >= steady.len() {
            1.0
        } else {
            -1.0
        },
        speed: steady.iter().map(|(_, v)| v.abs()).sum::<f64>() / n,
        pressure: pressures.iter().map(|p| mean_of(p)).reduce(f64::max),
    })
}

/// The direction of motion a ratio belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    Extension,
    Retraction,
}

impl Direction {
    fn words(self) -> &'static str {
        match self {
            Direction::Extension => "extension",
            Direction::Retraction => "retraction",
        }
    }
}

/// Data over model ratio of one direction in one experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Quotient {
    pub experiment: String,
    pub k: f64,
    /// The measured mean rod speed (m/s) and highest mean chamber pressure (Pa) there.
    pub speed: f64,
    pub pressure: Option<f64>,
}

/// Data over model ratio of one direction, over the experiments: median and range.
#[derive(Clone, Debug, PartialEq)]
pub struct Balance {
    pub direction: Direction,
    pub quotients: Vec<Quotient>,
    /// Experiments whose measured `omega / v` has the opposite sign of the model's.
    pub sign_flipped: usize,
}

impl Balance {
    pub fn k(&self) -> f64 {
        let mut q: Vec<f64> = self.quotients.iter().map(|q| q.k).collect();
        q.sort_by(f64::total_cmp);
        q[q.len() / 2]
    }

    fn range(&self) -> (f64, f64) {
        self.quotients
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| {
                (lo.min(q.k), hi.max(q.k))
            })
    }

    fn consistent(&self) -> bool {
        (self.k() - 1.0).abs() <= TOLERANCE
    }

    fn words(&self, speed: &str, position: &str) -> String {
        let k = self.k();
        let (lo, hi) = self.range();
        let spread = if self.quotients.len() > 1 {
            format!(
                " ({} experiments, {:+.1} to {:+.1} %)",
                self.quotients.len(),
                100.0 * (lo - 1.0),
                100.0 * (hi - 1.0)
            )
        } else {
            String::new()
        };
        let mut text = format!(
            "{}: {speed} per unit of {position} velocity is {:+.1} % against the model's{spread}",
            self.direction.words(),
            100.0 * (k - 1.0)
        );
        if self.sign_flipped > 0 {
            text += &format!(
                "; {speed} has the opposite sign of the model's in {} experiment(s) (magnitudes compared)",
                self.sign_flipped
            );
        }
        text
    }
}

/// How a direction's quotient grows with the pressure the pump works against, over the
/// experiments, when they span at least [`TREND_SPAN`] of it and the growth is clear
/// ([`TREND_T`] standard errors) and material ([`TREND_MIN`] over the span).
/// Experiments far off the line (an outlier test on the median absolute residual) are
/// set aside and named. With the area the pump fills (m²), the leakage the growth
/// amounts to.
fn trend(b: &Balance, area: Option<f64>, speed: &str, position: &str) -> Option<String> {
    let all: Vec<Point> = b
        .quotients
        .iter()
        .filter_map(|q| {
            Some(Point {
                name: &q.experiment,
                p: q.pressure?,
                k: q.k,
                v: q.speed,
            })
        })
        .collect();
    let first = Line::through(&all)?;
    let mut residuals: Vec<f64> = all.iter().map(|pt| first.residual(pt).abs()).collect();
    residuals.sort_by(f64::total_cmp);
    let mad = residuals[residuals.len() / 2];
    let (kept, aside): (Vec<Point>, Vec<Point>) = all
        .iter()
        .cloned()
        .partition(|pt| mad == 0.0 || first.residual(pt).abs() <= OUTLIER * mad);
    let line = Line::through(&kept)?;
    let (lo, hi) = line.span;
    if line.slope.abs() <= TREND_T * line.se || (line.slope * (hi - lo)).abs() < TREND_MIN {
        return None;
    }
    let mut text = format!(
        "{}: {speed} per unit of {position} velocity changes by {:+.2} % per 10 bar of the \
         highest chamber pressure ({:.1} to {:.1} bar over {} experiments",
        b.direction.words(),
        100.0 * line.slope * 1e6,
        lo / 1e5,
        hi / 1e5,
        kept.len()
    );
    if !aside.is_empty() {
        let names: Vec<&str> = aside.iter().map(|pt| pt.name).collect();
        text += &format!("; {} set aside, off the line", names.join(", "));
    }
    text += ")";
    if let Some(a) = area.filter(|_| line.slope > 0.0) {
        text += &format!(
            ": about {:.2e} m^3/(s Pa) more leakage than the model's, if it is leakage",
            line.slope * a * line.v / line.k
        );
    }
    Some(text)
}

/// One experiment's quotient `k` at its pressure `p` (Pa) and rod speed `v` (m/s).
#[derive(Clone)]
struct Point<'a> {
    name: &'a str,
    p: f64,
    k: f64,
    v: f64,
}

/// The least-squares line `k(p)` through points, with the standard error of its slope,
/// the points' mean `k` and `v`, and their pressure span.
struct Line {
    span: (f64, f64),
    p: f64,
    k: f64,
    v: f64,
    slope: f64,
    se: f64,
}

impl Line {
    /// None for fewer than three points or a pressure span below [`TREND_SPAN`].
    fn through(pts: &[Point]) -> Option<Line> {
        let (lo, hi) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), pt| {
                (lo.min(pt.p), hi.max(pt.p))
            });
        if pts.len() < 3 || hi - lo < TREND_SPAN {
            return None;
        }
        let n = pts.len() as f64;
        let mean = |f: fn(&Point) -> f64| pts.iter().map(f).sum::<f64>() / n;
        let (p, k, v) = (mean(|pt| pt.p), mean(|pt| pt.k), mean(|pt| pt.v));
        let sxx: f64 = pts.iter().map(|pt| (pt.p - p).powi(2)).sum();
        let slope = pts.iter().map(|pt| (pt.p - p) * (pt.k - k)).sum::<f64>() / sxx;
        let mut line = Line {
            span: (lo, hi),
            p,
            k,
            v,
            slope,
            se: 0.0,
        };
        let scatter: f64 = pts.iter().map(|pt| line.residual(pt).powi(2)).sum();
        line.se = (scatter / (n - 2.0) / sxx).sqrt();
        Some(line)
    }

    fn residual(&self, pt: &Point) -> f64 {
        pt.k - self.k - self.slope * (pt.p - self.p)
    }
}

/// The areas of the model's cylinder: (piston side, rod side), when it has exactly one
/// `cylinder` block.
fn cylinder_areas(d: &Diagram, scope: &Scope) -> Option<(f64, f64)> {
    let mut cylinders = d.blocks.values().filter(|b| b.kind == "cylinder");
    let c = cylinders.next()?;
    if cylinders.next().is_some() {
        return None;
    }
    let p = Params::new(&c.params, scope);
    let ap = p.number("ap", 1.3e-3, "", "").ok()?;
    let ab = p.number("ab", ap, "", "").ok()?;
    Some((ap, ab))
}

/// The rod diameter of a piston area and an annulus area.
fn rod_diameter(ap: f64, ab: f64) -> f64 {
    (4.0 * (ap - ab).max(0.0) / PI).sqrt()
}

/// What the two directions' balances together say.
fn verdict(ext: &Balance, ret: &Balance, areas: Option<(f64, f64)>, speed: &str) -> String {
    let (ke, kr) = (ext.k(), ret.k());
    if ext.consistent() && ret.consistent() {
        return format!(
            "the data balance as the model's displacement and areas do, within {:.0} %, in both directions",
            100.0 * TOLERANCE
        );
    }
    if (ke / kr - 1.0).abs() <= TOLERANCE {
        let s = 0.5 * (ke + kr);
        return format!(
            "one factor, {s:.3}, in both directions: a scale error. {speed} reads {:.1} % {} (or the position \
             sensor {} as much, or the displacement differs by it; effect speed_sensor_scale, k_s {s:.3})",
            100.0 * (s - 1.0).abs(),
            if s > 1.0 { "high" } else { "low" },
            if s > 1.0 { "low by" } else { "high by" },
        );
    }
    let mut words = Vec::new();
    for b in [ext, ret] {
        let k = b.k();
        if b.consistent() {
            continue;
        }
        words.push(if k < 1.0 {
            format!(
                "in {} the shaft turns less than the model's pump needs for this flow: {speed} reads low, \
                 or the area filled in {} is smaller than the model's",
                b.direction.words(),
                b.direction.words()
            )
        } else {
            format!(
                "in {} the shaft turns more than the model's pump needs: leakage the model lacks, {speed} reading \
                 high, or a larger area",
                b.direction.words()
            )
        });
    }
    if let Some((ap, ab)) = areas.filter(|_| !ret.consistent()) {
        let d = rod_diameter(ap, ab);
        let as_measured = rod_diameter(ap, kr * ab);
        let mut rod = format!(
            "if {speed} is right, the retraction balance fits a {:.1} mm rod, not the model's {:.1} mm \
             (effect rod_diameter, k_ab {kr:.3})",
            1e3 * as_measured,
            1e3 * d
        );
        if !ext.consistent() && kr / ke < 1.0 {
            rod += &format!(
                "; with {speed}'s scale taken from extension ({ke:.3}), a {:.1} mm rod (k_ab {:.3})",
                1e3 * rod_diameter(ap, kr / ke * ab),
                kr / ke
            );
        }
        words.push(rod);
    }
    words.join("; ")
}

/// The flow-balance findings: for each measured shaft speed and rod position the model
/// outputs, one per direction and one that reads them together.
pub fn check(d: &Diagram, scope: &Scope, exps: &[Experiment], traces: &[Trace]) -> Vec<Finding> {
    let Some(first) = traces.first() else {
        return Vec::new();
    };
    let of = |q: Quantity| -> Vec<&str> {
        first
            .names
            .iter()
            .zip(&first.quantities)
            .filter(|(name, qq)| **qq == q && exps.iter().any(|e| e.table.column(name).is_some()))
            .map(|(name, _)| name.as_str())
            .collect()
    };
    let pressures = of(Quantity::Pressure);
    let mut out = Vec::new();
    for speed in of(Quantity::AngularSpeed) {
        for position in of(Quantity::Position) {
            out.extend(pair(d, scope, exps, traces, speed, position, &pressures));
        }
    }
    if out.is_empty() {
        out.push(Finding {
            check: Check::FlowBalance,
            subject: "flows".into(),
            consistent: true,
            text:
                "nothing to balance: the data measure no shaft speed together with a position the \
                   model outputs"
                    .into(),
        });
    }
    out
}

/// The balance of `speed` against `position`; `pressures`, every measured pressure,
/// place each quotient on the leakage trend (by the highest of them).
fn pair(
    d: &Diagram,
    scope: &Scope,
    exps: &[Experiment],
    traces: &[Trace],
    speed: &str,
    position: &str,
    pressures: &[&str],
) -> Vec<Finding> {
    let subject = format!("{speed} against {position}");
    let mut ext = Balance {
        direction: Direction::Extension,
        quotients: Vec::new(),
        sign_flipped: 0,
    };
    let mut ret = Balance {
        direction: Direction::Retraction,
        ..ext.clone()
    };
    for (e, tr) in exps.iter().zip(traces) {
        let measured: Vec<&[f64]> = pressures.iter().filter_map(|n| e.table.column(n)).collect();
        let (Some(xm), Some(wm), Some(xs), Some(ws)) = (
            e.table.column(position),
            e.table.column(speed),
            tr.channel(position),
            tr.channel(speed),
        ) else {
            continue;
        };
        let data = ratios(&e.table.time, xm, wm, &measured);
        let model = ratios(&tr.time, xs, ws, &[]);
        for (b, (dr, mr)) in [(&mut ext, (data.0, model.0)), (&mut ret, (data.1, model.1))] {
            if let (Some(dr), Some(mr)) = (dr, mr) {
                b.quotients.push(Quotient {
                    experiment: e.name.clone(),
                    k: dr.value / mr.value,
                    speed: dr.speed,
                    pressure: dr.pressure,
                });
                b.sign_flipped += usize::from(dr.sign != mr.sign);
            }
        }
    }
    if ext.quotients.is_empty() || ret.quotients.is_empty() {
        return vec![Finding {
            check: Check::FlowBalance,
            subject,
            consistent: true,
            text: "too little steady motion in one direction or both to balance flows".into(),
        }];
    }
    let mut out: Vec<Finding> = [&ext, &ret]
        .iter()
        .map(|b| Finding {
            check: Check::FlowBalance,
            subject: subject.clone(),
            consistent: b.consistent(),
            text: b.words(speed, position),
        })
        .collect();
    let areas = cylinder_areas(d, scope);
    out.push(Finding {
        check: Check::FlowBalance,
        subject: subject.clone(),
        consistent: ext.consistent() && ret.consistent(),
        text: verdict(&ext, &ret, areas, speed),
    });
    for (b, area) in [(&ext, areas.map(|a| a.0)), (&ret, areas.map(|a| a.1))] {
        if let Some(text) = trend(b, area, speed, position) {
            out.push(Finding {
                check: Check::FlowBalance,
                subject: subject.clone(),
                consistent: false,
                text,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Out at 12.5 mm/s from 1 to 3 s, back from 5 to 7 s, and the shaft speed of a
    /// pump of displacement `d` filling `a_out`, then `a_back`.
    fn record(a_out: f64, a_back: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (d, speed, dt) = (1.6e-6 / (2.0 * PI), 12.5e-3, 1e-3);
        let t: Vec<f64> = (0..8000).map(|i| i as f64 * dt).collect();
        let v = |t: f64| match t {
            t if (1.0..3.0).contains(&t) => speed,
            t if (5.0..7.0).contains(&t) => -speed,
            _ => 0.0,
        };
        let x = t
            .iter()
            .scan(0.0, |x, &t| {
                let now = *x;
                *x += v(t) * dt;
                Some(now)
            })
            .collect();
        let a = |v: f64| if v > 0.0 { a_out } else { a_back };
        let w = t.iter().map(|&t| a(v(t)) * v(t).abs() / d).collect();
        (t, x, w)
    }

    #[test]
    fn steady_ratios_are_the_areas_over_the_displacement() {
        let (t, x, w) = record(1.963e-3, 1.649e-3);
        let (e, r) = ratios(&t, &x, &w, &[]);
        let d = 1.6e-6 / (2.0 * PI);
        let (e, r) = (e.unwrap(), r.unwrap());
        assert!((e.value - 1.963e-3 / d).abs() < 1e-9 * e.value, "{e:?}");
        assert!((r.value - 1.649e-3 / d).abs() < 1e-9 * r.value, "{r:?}");
        assert_eq!((e.sign, r.sign), (1.0, -1.0));
        assert!(e.samples > 1500 && r.samples > 1500);
    }

    fn balance(direction: Direction, k: f64) -> Balance {
        Balance {
            direction,
            quotients: vec![Quotient {
                experiment: "run".into(),
                k,
                speed: 12.5e-3,
                pressure: None,
            }],
            sign_flipped: 0,
        }
    }

    #[test]
    fn one_factor_in_both_directions_is_a_scale_error() {
        let text = verdict(
            &balance(Direction::Extension, 1.137),
            &balance(Direction::Retraction, 1.14),
            None,
            "omega",
        );
        assert!(
            text.contains("a scale error. omega reads 13.9 % high"),
            "{text}"
        );
    }

    #[test]
    fn a_retraction_alone_off_gives_the_rod_it_fits() {
        // 50 mm bore, 20 mm rod in the model; the data's rod side is that of a 26 mm rod.
        let ap = PI / 4.0 * 0.05f64.powi(2);
        let ab = ap - PI / 4.0 * 0.02f64.powi(2);
        let ab_true = ap - PI / 4.0 * 0.026f64.powi(2);
        let text = verdict(
            &balance(Direction::Extension, 1.0),
            &balance(Direction::Retraction, ab_true / ab),
            Some((ap, ab)),
            "omega",
        );
        assert!(
            text.contains("the retraction balance fits a 26.0 mm rod, not the model's 20.0 mm"),
            "{text}"
        );
        assert!(
            text.contains("in retraction the shaft turns less"),
            "{text}"
        );
    }
}
