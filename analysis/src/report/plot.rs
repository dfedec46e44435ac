//! SVG plots (plotters, SVG backend only): measured against model with the failure
//! regions shaded and the residual below, Bode comparisons, and the error ladder. Each
//! function returns the SVG text.

use crate::metrics::ExperimentFit;
use crate::regions::{Region, RegionKind};
use crate::report::{FrfPlot, Ladder};
use plotters::coord::Shift;
use plotters::prelude::*;
use servoscope_engine::error::{Error, Result};
use servoscope_engine::units::Quantity;

/// Plot size in pixels.
const W: u32 = 900;
const H: u32 = 560;
/// Most points drawn per series (min-max decimation beyond).
const MAX_POINTS: usize = 2000;

const MEASURED: RGBColor = RGBColor(30, 30, 30);
const MODEL: RGBColor = RGBColor(214, 39, 40);
const RESIDUAL: RGBColor = RGBColor(31, 119, 180);
const SHADE_TIME: RGBColor = RGBColor(255, 127, 14);
const SHADE_COND: RGBColor = RGBColor(148, 103, 189);
const PALETTE: [RGBColor; 6] = [
    RGBColor(30, 30, 30),
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
];

fn plot_err<E: std::fmt::Display>(e: E) -> Error {
    Error::Data(format!("plot: {e}"))
}

/// Display scale and unit of a quantity (plots read better in mm and bar than in SI).
pub fn display_unit(q: Quantity) -> (f64, &'static str) {
    match q {
        Quantity::Position => (1e3, "mm"),
        Quantity::Velocity => (1e3, "mm/s"),
        Quantity::Pressure => (1e-5, "bar"),
        Quantity::Flow => (6e4, "l/min"),
        Quantity::Force => (1e-3, "kN"),
        Quantity::Volume => (1e6, "cm^3"),
        q => (1.0, q.si_unit()),
    }
}

/// Min-max decimation of (t, y) to about `MAX_POINTS` points, non-finite values dropped.
pub(crate) fn decimate(t: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> = t
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .collect();
    if pts.len() <= MAX_POINTS {
        return pts;
    }
    let bucket = pts.len().div_ceil(MAX_POINTS / 2);
    let mut out = Vec::with_capacity(MAX_POINTS + 2);
    for c in pts.chunks(bucket) {
        let (mut lo, mut hi) = (0, 0);
        for (k, p) in c.iter().enumerate() {
            if p.1 < c[lo].1 {
                lo = k;
            }
            if p.1 > c[hi].1 {
                hi = k;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push(c[a]);
        if b != a {
            out.push(c[b]);
        }
    }
    out
}

/// A padded range covering the finite values (a unit range around a constant).
fn range_of<'a>(vals: impl Iterator<Item = &'a f64>) -> (f64, f64) {
    let (lo, hi) = vals
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(hi.abs()) || span == 0.0 {
        let pad = if lo.abs() > 0.0 { 0.1 * lo.abs() } else { 1.0 };
        return (lo - pad, hi + pad);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

/// Shaded spans of the strongest `MAX_SHADED` regions.
fn shaded_spans(regions: &[&Region]) -> Vec<(f64, f64, RGBColor)> {
    const MAX_SHADED: usize = 3;
    let mut regions = regions.to_vec();
    regions.sort_by(|a, b| b.ratio.total_cmp(&a.ratio));
    let mut out = Vec::new();
    for r in regions.iter().take(MAX_SHADED) {
        let colour = if r.kind == RegionKind::Time {
            SHADE_TIME
        } else {
            SHADE_COND
        };
        for s in r.spans.iter().take(200) {
            out.push((s.0, s.1, colour));
        }
    }
    out
}

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
/// A labelled, coloured polyline.
type Series<'s> = (&'s str, Vec<(f64, f64)>, RGBColor);

#[allow(clippy::too_many_arguments)]
fn time_panel(
    area: &Area,
    title: &str,
    y_label: &str,
    t_range: (f64, f64),
    series: &[Series],
    shades: &[(f64, f64, RGBColor)],
    x_label: bool,
) -> Result<()> {
    let (y0, y1) = range_of(series.iter().flat_map(|s| s.1.iter().map(|p| &p.1)));
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(if x_label { 40 } else { 25 })
        .y_label_area_size(75)
        .build_cartesian_2d(t_range.0..t_range.1, y0..y1)
        .map_err(plot_err)?;
    let mut mesh = chart.configure_mesh();
    mesh.y_desc(y_label)
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15));
    if x_label {
        mesh.x_desc("time (s)");
    }
    mesh.draw().map_err(plot_err)?;
    chart
        .draw_series(shades.iter().map(|&(a, b, c)| {
            Rectangle::new(
                [(a, y0), (b.max(a + 1e-9 * (t_range.1 - t_range.0)), y1)],
                c.mix(0.18).filled(),
            )
        }))
        .map_err(plot_err)?;
    for (label, pts, colour) in series {
        let c = *colour;
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(1)))
            .map_err(plot_err)?
            .label(*label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(plot_err)?;
    Ok(())
}

/// Measured against model for channel `c` of `fit` (top) and the residual (bottom),
/// with the spans of the three strongest `regions` shaded (time windows orange,
/// conditions purple).
pub fn fit_plot(fit: &ExperimentFit, c: usize, regions: &[&Region]) -> Result<String> {
    let (Some(ch), Some(meas), Some(sim)) = (
        fit.channels.get(c),
        fit.measured.get(c),
        fit.simulated.get(c),
    ) else {
        return Err(Error::Usage(format!(
            "plot: experiment {} has no channel {c}",
            fit.name
        )));
    };
    let n = fit.time.len().min(meas.len()).min(sim.len());
    let t = &fit.time[..n];
    let (scale, unit) = display_unit(ch.quantity);
    let m: Vec<f64> = meas[..n].iter().map(|v| v * scale).collect();
    let s: Vec<f64> = sim[..n].iter().map(|v| v * scale).collect();
    let e: Vec<f64> = s.iter().zip(&m).map(|(s, m)| s - m).collect();
    let t_range = if n >= 2 && t[n - 1] > t[0] {
        (t[0], t[n - 1])
    } else {
        (0.0, 1.0)
    };
    let shades = shaded_spans(regions);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (top, bottom) = root.split_vertically(H * 62 / 100);
        time_panel(
            &top,
            &format!("{}: {} measured and model", fit.name, ch.channel),
            &format!("{} ({unit})", ch.channel),
            t_range,
            &[
                ("measured", decimate(t, &m), MEASURED),
                ("model", decimate(t, &s), MODEL),
            ],
            &shades,
            false,
        )?;
        time_panel(
            &bottom,
            &format!(
                "residual (model - measured), NRMSE {:.2} %",
                100.0 * ch.nrmse
            ),
            &format!("error ({unit})"),
            t_range,
            &[("residual", decimate(t, &e), RESIDUAL)],
            &shades,
            true,
        )?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// Bode comparison: gain (dB) and phase (deg) over log frequency, one line per curve;
/// with `min_coherence` set, bins below it are left out of measured curves.
pub fn bode_plot(plot: &FrfPlot) -> Result<String> {
    let curves: Vec<(String, crate::freq::Frf)> = plot
        .curves
        .iter()
        .map(|c| {
            (
                c.label.clone(),
                match plot.min_coherence {
                    Some(g) => c.frf.gate(g),
                    None => c.frf.clone(),
                },
            )
        })
        .collect();
    let freqs = curves
        .iter()
        .flat_map(|c| c.1.freq.iter())
        .filter(|f| **f > 0.0 && f.is_finite());
    let (f0, f1) = freqs.fold((f64::INFINITY, 0.0f64), |(a, b), &f| (a.min(f), b.max(f)));
    let (f0, f1) = if f0.is_finite() && f1 > f0 {
        (f0, f1)
    } else {
        (0.1, 100.0)
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (top, bottom) = root.split_vertically(H / 2);
        let panels: [(&Area, &str, bool); 2] =
            [(&top, "gain (dB)", false), (&bottom, "phase (deg)", true)];
        for (area, label, is_phase) in panels {
            let vals: Vec<Vec<(f64, f64)>> = curves
                .iter()
                .map(|(_, r)| {
                    let y = if is_phase {
                        r.phase.clone()
                    } else {
                        r.mag_db()
                    };
                    r.freq
                        .iter()
                        .zip(y)
                        .filter(|(f, y)| **f > 0.0 && y.is_finite())
                        .map(|(f, y)| (*f, y))
                        .collect()
                })
                .collect();
            let (y0, y1) = range_of(vals.iter().flat_map(|v| v.iter().map(|p| &p.1)));
            let title = if is_phase {
                String::new()
            } else {
                format!("{}: {} / {}", plot.title, plot.output, plot.input)
            };
            let mut chart = ChartBuilder::on(area)
                .caption(title, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(if is_phase { 40 } else { 25 })
                .y_label_area_size(75)
                .build_cartesian_2d((f0..f1).log_scale(), y0..y1)
                .map_err(plot_err)?;
            let mut mesh = chart.configure_mesh();
            mesh.y_desc(label)
                .label_style(("sans-serif", 13))
                .axis_desc_style(("sans-serif", 15));
            if is_phase {
                mesh.x_desc("frequency (Hz)");
            }
            mesh.draw().map_err(plot_err)?;
            for (k, ((name, _), pts)) in curves.iter().zip(&vals).enumerate() {
                let c = PALETTE[k % PALETTE.len()];
                chart
                    .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))
                    .map_err(plot_err)?
                    .label(name.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::LowerLeft)
                .draw()
                .map_err(plot_err)?;
        }
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// The error ladder: one bar per step (baseline, calibrated, + effect ...), the value
/// written above each bar.
pub fn ladder_plot(ladder: &Ladder) -> Result<String> {
    let steps: Vec<(&str, f64)> = ladder
        .steps
        .iter()
        .map(|(l, v)| (l.as_str(), if v.is_finite() { *v } else { 0.0 }))
        .collect();
    let n = steps.len().max(1);
    let top = steps.iter().map(|s| s.1).fold(0.0f64, f64::max);
    let top = if top > 0.0 { top * 1.2 } else { 1.0 };
    let bottom = steps.iter().map(|s| s.1).fold(0.0f64, f64::min) * 1.2;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (W, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let labels: Vec<String> = steps.iter().map(|s| s.0.to_string()).collect();
        let mut chart = ChartBuilder::on(&root)
            .caption(&ladder.title, ("sans-serif", 18))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(75)
            .build_cartesian_2d(-0.5f64..(n as f64 - 0.5), bottom..top)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n)
            .x_label_formatter(&|x| {
                let k = x.round();
                if (x - k).abs() < 1e-6 && k >= 0.0 {
                    labels.get(k as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .x_desc("model step")
            .y_desc(ladder.metric.as_str())
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 15))
            .draw()
            .map_err(plot_err)?;
        chart
            .draw_series(steps.iter().enumerate().map(|(k, s)| {
                let x = k as f64;
                Rectangle::new([(x - 0.3, 0.0), (x + 0.3, s.1)], RESIDUAL.mix(0.7).filled())
            }))
            .map_err(plot_err)?;
        chart
            .draw_series(steps.iter().enumerate().map(|(k, s)| {
                Text::new(
                    format!("{:.3}", s.1),
                    (k as f64 - 0.1, s.1.max(0.0) + 0.06 * (top - bottom)),
                    ("sans-serif", 14),
                )
            }))
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}
