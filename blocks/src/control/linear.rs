//! Linear dynamic blocks.

use crate::signal::common::{in_out, limits, quantity, ratio_unit};
use servoscope_engine::{Block, BlockSpec, Built, Io, ParamError, ParamResult, Params, Quantity};
use std::f64::consts::TAU;

/// First-order lag: `tau dy/dt = gain u - y`, `y(0) = x0`. One state (the output).
/// (docs/effects.md `sensor_lag` is this block with tau = tau_s.)
pub struct FirstOrderLag {
    tau: f64,
    gain: f64,
    x0: f64,
}

impl Block for FirstOrderLag {
    fn init(&self, x: &mut [f64], _d: &mut [f64]) {
        x[0] = self.x0;
    }
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.x[0];
    }
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let (u, y) = (io.u[0], io.x[0]);
        dx[0] = (self.gain * u - y) / self.tau;
    }
}

pub fn build_first_order_lag(p: &Params) -> ParamResult<Built> {
    let (q, out) = in_out(p, "signal")?;
    let tau = p.positive("tau", 1.0, "s", "time constant")?;
    let gain = p.number("gain", 1.0, &ratio_unit(out, q), "static gain")?;
    let x0 = p.number("x0", 0.0, out.si_unit(), "initial output")?;
    Ok(Built::new(
        BlockSpec::new()
            .input_lagged("u", q, "input")
            .output("y", out, "lagged output")
            .state("y", out),
        FirstOrderLag { tau, gain, x0 },
    ))
}

/// Integrator `dy/dt = u`, `y(0) = x0`, optionally limited and resettable.
///
/// Limits (`lower`, `upper`, unlimited by default): the state stops at a limit (its
/// derivative is zeroed while `u` pushes outwards) and the output is clamped to them —
/// the limited integrator of the Alaydi paper (relief valve).
/// Reset (`reset_input` = 1 adds the input `reset` [signal]): while `reset > 0.5` the
/// state is held, and at the located rising crossing of `reset` through 0.5 it is set to
/// `x0` (event function `g = reset - 0.5`).
///
/// The input must be the rate of the output (`quantity` = the rate of `out`: velocity
/// for a position, angular speed for an angle, flow for a volume), or either of them a
/// plain signal: integrating a torque into an angular speed is refused.
pub struct Integrator {
    x0: f64,
    lower: f64,
    upper: f64,
    reset: bool,
}

impl Block for Integrator {
    fn init(&self, x: &mut [f64], _d: &mut [f64]) {
        x[0] = self.x0;
    }
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.x[0].clamp(self.lower, self.upper);
    }
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let (u, x) = (io.u[0], io.x[0]);
        dx[0] = if (self.reset && io.u[1] > 0.5)
            || (x >= self.upper && u > 0.0)
            || (x <= self.lower && u < 0.0)
        {
            0.0
        } else {
            u
        };
    }
    fn zero_crossings(&self, io: &Io, g: &mut [f64]) {
        if self.reset {
            g[0] = io.u[1] - 0.5;
        }
    }
    fn on_zero_crossing(&mut self, _k: usize, _t: f64, u: &[f64], x: &mut [f64], _d: &mut [f64]) {
        if self.reset && u[1] > 0.5 {
            x[0] = self.x0;
        }
    }
}

pub fn build_integrator(p: &Params) -> ParamResult<Built> {
    let (q, out) = in_out(p, "signal")?;
    if q != Quantity::Signal && out != Quantity::Signal && out.rate() != Some(q) {
        let right = match out.rate() {
            Some(r) => format!("the rate of {} is {}", out.name(), r.name()),
            None => format!("{} has no rate quantity here", out.name()),
        };
        return Err(ParamError::new(
            "quantity",
            format!(
                "integrating {} does not give {}: {right} (use \"signal\" for an untyped rate)",
                q.name(),
                out.name()
            ),
        ));
    }
    let x0 = p.number("x0", 0.0, out.si_unit(), "initial output")?;
    let (lower, upper) = limits(
        p,
        ("lower", "lower limit of the state (default: none)"),
        ("upper", "upper limit of the state (default: none)"),
        out.si_unit(),
    )?;
    if x0 < lower || x0 > upper {
        return Err(ParamError::new(
            "x0",
            format!("must be inside [lower, upper] = [{lower}, {upper}], got {x0}"),
        ));
    }
    let reset = p.flag("reset_input", false, "adds the input reset")?;
    let mut spec = BlockSpec::new().input_lagged("u", q, "rate of the output");
    if reset {
        let about = "held while > 0.5; its rise through 0.5 resets the state to x0";
        spec = spec
            .input_lagged("reset", Quantity::Signal, about)
            .zero_crossings(1);
    }
    Ok(Built::new(
        spec.output("y", out, "the integral").state("y", out),
        Integrator {
            x0,
            lower,
            upper,
            reset,
        },
    ))
}

/// A proper SISO transfer function `num(s)/den(s)` realised in (diagonally scaled)
/// controllable canonical form.
///
/// With `den = s^n + a1 s^(n-1) + ... + an` (normalised) and `num = b0 s^n + ... + bn`:
/// `x0' = x1, ..., x(n-1)' = u - an x0 - ... - a1 x(n-1)`,
/// `y = sum_k (b(n-k) - a(n-k) b0) x_k + b0 u`.
/// The states are scaled, `z_k = sigma_k x_k` with `sigma_0 = |an|` and
/// `sigma_k = sigma_0 / w^k` (`w` = max_k |a_k|^(1/k), a frequency scale), so that they
/// have the size of the input: without scaling a 3rd-order spool model would carry
/// states of order 1e-7 that no absolute tolerance could resolve.
#[derive(Clone, Debug)]
pub struct Siso {
    n: usize,
    w: f64,
    beta: f64,
    alpha: Vec<f64>,
    gamma: Vec<f64>,
    d: f64,
}

impl Siso {
    /// From coefficient lists, highest power first. Errors name the problem.
    pub fn new(num: &[f64], den: &[f64]) -> Result<Siso, (&'static str, String)> {
        let den: Vec<f64> = den.iter().copied().skip_while(|&v| v == 0.0).collect();
        let num: Vec<f64> = num.iter().copied().skip_while(|&v| v == 0.0).collect();
        if den.is_empty() {
            return Err(("den", "must have a non-zero coefficient".into()));
        }
        if num.len() > den.len() {
            return Err((
                "num",
                format!(
                    "improper transfer function: numerator degree {} exceeds denominator degree {}",
                    num.len() - 1,
                    den.len() - 1
                ),
            ));
        }
        if den.iter().chain(num.iter()).any(|v| !v.is_finite()) {
            return Err(("den", "coefficients must be finite".into()));
        }
        let n = den.len() - 1;
        let a: Vec<f64> = den.iter().map(|v| v / den[0]).collect(); // a[0] = 1
        let mut b = vec![0.0; n + 1];
        for (i, v) in num.iter().enumerate() {
            b[n + 1 - num.len() + i] = v / den[0];
        }
        let b0 = b[0];
        if n == 0 {
            return Ok(Siso {
                n,
                w: 1.0,
                beta: 0.0,
                alpha: vec![],
                gamma: vec![],
                d: b0,
            });
        }
        let mut w: f64 = 0.0;
        for (k, ak) in a.iter().enumerate().skip(1) {
            w = w.max(ak.abs().powf(1.0 / k as f64));
        }
        if w == 0.0 || !w.is_finite() {
            w = 1.0;
        }
        let sigma0 = if a[n] != 0.0 {
            a[n].abs()
        } else {
            w.powi(n as i32)
        };
        let sigma = |k: usize| sigma0 / w.powi(k as i32);
        let beta = sigma(n - 1);
        let alpha = (0..n).map(|k| beta * a[n - k] / sigma(k)).collect();
        let gamma = (0..n)
            .map(|k| (b[n - k] - a[n - k] * b0) / sigma(k))
            .collect();
        Ok(Siso {
            n,
            w,
            beta,
            alpha,
            gamma,
            d: b0,
        })
    }
    pub fn order(&self) -> usize {
        self.n
    }
    /// Whether the input reaches the output directly (biproper).
    pub fn direct(&self) -> bool {
        self.d != 0.0
    }
    #[inline]
    pub fn output(&self, x: &[f64], u: f64) -> f64 {
        let mut y = self.d * u;
        for (g, xk) in self.gamma.iter().zip(x) {
            y += g * xk;
        }
        y
    }
    #[inline]
    pub fn derivatives(&self, x: &[f64], u: f64, dx: &mut [f64]) {
        let n = self.n;
        if n == 0 {
            return;
        }
        for k in 0..n - 1 {
            dx[k] = self.w * x[k + 1];
        }
        let mut s = self.beta * u;
        for (a, xk) in self.alpha.iter().zip(x) {
            s -= a * xk;
        }
        dx[n - 1] = s;
    }
}

fn siso_or_err(num: &[f64], den: &[f64]) -> ParamResult<Siso> {
    Siso::new(num, den).map_err(|(name, msg)| ParamError::new(name, msg))
}

fn siso_built(siso: Siso, q: Quantity, out: Quantity, label: &str) -> Built {
    let mut spec = if siso.direct() {
        BlockSpec::new().input("u", q, "input")
    } else {
        BlockSpec::new().input_lagged("u", q, "input")
    };
    spec = spec.output("y", out, "filtered output");
    for k in 0..siso.order() {
        spec = spec.state(format!("{label}{k}"), q);
    }
    Built::new(spec, TransferFunction { siso })
}

/// Transfer function `y(s)/u(s) = num(s)/den(s)` (coefficients highest power first;
/// proper: deg num <= deg den). Strictly proper: the input is lagged; biproper: direct.
/// States (zero initial) of the scaled controllable canonical form of [`Siso`], declared
/// with the input quantity.
pub struct TransferFunction {
    siso: Siso,
}

impl Block for TransferFunction {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = self.siso.output(io.x, io.u[0]);
    }
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        self.siso.derivatives(io.x, io.u[0], dx);
    }
}

pub fn build_transfer_function(p: &Params) -> ParamResult<Built> {
    let num = p.list(
        "num",
        &[1.0],
        "s^k",
        "numerator coefficients, highest power first",
    )?;
    let den = p.list(
        "den",
        &[1.0, 1.0],
        "s^k",
        "denominator coefficients, highest power first",
    )?;
    let (q, out) = in_out(p, "signal")?;
    Ok(siso_built(siso_or_err(&num, &den)?, q, out, "x"))
}

/// Second-order system `gain wn^2 / (s^2 + 2 zeta wn s + wn^2)` (spool, coil-spool
/// presets of the Alaydi paper).
pub fn build_second_order(p: &Params) -> ParamResult<Built> {
    let (q, out) = in_out(p, "signal")?;
    let gain = p.number("gain", 1.0, &ratio_unit(out, q), "static gain")?;
    let wn = p.positive("wn", TAU * 25.0, "rad/s", "natural frequency")?;
    let zeta = p.non_negative("zeta", 0.7, "1", "damping ratio")?;
    let siso = siso_or_err(&[gain * wn * wn], &[1.0, 2.0 * zeta * wn, wn * wn])?;
    Ok(siso_built(siso, q, out, "x"))
}

/// Filtered derivative `y = s / (tf s + 1) u`: state `tf dx/dt = u - x`,
/// `y = (u - x) / tf` (direct input). Set `out` to the rate's quantity (position ->
/// velocity).
pub struct FilteredDerivative {
    tf: f64,
}

impl Block for FilteredDerivative {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let (u, filter) = (io.u[0], io.x[0]);
        y[0] = (u - filter) / self.tf;
    }
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let (u, filter) = (io.u[0], io.x[0]);
        dx[0] = (u - filter) / self.tf;
    }
}

pub fn build_derivative(p: &Params) -> ParamResult<Built> {
    let tf = p.positive("tf", 1e-3, "s", "filter time constant")?;
    let (q, out) = in_out(p, "signal")?;
    Ok(Built::new(
        BlockSpec::new()
            .input("u", q, "input")
            .output("y", out, "filtered rate of the input")
            .state("filter", q),
        FilteredDerivative { tf },
    ))
}

/// Lead-lag `y = gain (t_lead s + 1) / (t_lag s + 1) u`, via [`Siso`] (the input is
/// direct unless t_lead = 0).
pub type LeadLag = TransferFunction;

pub fn build_lead_lag(p: &Params) -> ParamResult<Built> {
    let (q, out) = in_out(p, "signal")?;
    let gain = p.number("gain", 1.0, &ratio_unit(out, q), "static gain")?;
    let t_lead = p.non_negative("t_lead", 0.01, "s", "lead time constant")?;
    let t_lag = p.positive("t_lag", 0.001, "s", "lag time constant")?;
    let siso = siso_or_err(&[gain * t_lead, gain], &[t_lag, 1.0])?;
    Ok(siso_built(siso, q, out, "x"))
}

/// First-order high-pass `y = gain (s/wc) / (s/wc + 1) u` (Hopsan's SignalHP1Filter
/// without its output clamp): passes changes, forgets a constant input with the time
/// constant `1/wc`. Biproper (direct input).
pub fn build_high_pass(p: &Params) -> ParamResult<Built> {
    let (q, out) = in_out(p, "signal")?;
    let gain = p.number("gain", 1.0, &ratio_unit(out, q), "high-frequency gain")?;
    let wc = p.positive("wc", TAU * 1.0, "rad/s", "corner frequency")?;
    let siso = siso_or_err(&[gain / wc, 0.0], &[1.0 / wc, 1.0])?;
    Ok(siso_built(siso, q, out, "x"))
}

/// Notch filter `(s^2 + 2 zeta_z w s + w^2) / (s^2 + 2 zeta_p w s + w^2)`, `w = 2 pi freq`:
/// unit gain far from `freq`, gain `zeta_z / zeta_p` at it. Biproper (direct input).
pub fn build_notch(p: &Params) -> ParamResult<Built> {
    let f = p.positive("freq", 50.0, "Hz", "notch frequency")?;
    let zz = p.non_negative(
        "zeta_z",
        0.0,
        "1",
        "zero damping (depth: gain zeta_z/zeta_p)",
    )?;
    let zp = p.positive("zeta_p", 0.5, "1", "pole damping (width)")?;
    let q = quantity(
        p,
        "quantity",
        "signal",
        "quantity of the input and the output",
    )?;
    let w = TAU * f;
    let siso = siso_or_err(&[1.0, 2.0 * zz * w, w * w], &[1.0, 2.0 * zp * w, w * w])?;
    Ok(siso_built(siso, q, q, "x"))
}

/// State space `dx/dt = A x + B u`, `y = C x + D u`, `x(0) = x0`. With m inputs and p
/// outputs the ports are `u` / `y` when single, else `u1..um` / `y1..yp`; input j is
/// direct iff column j of D is non-zero. Inputs have the quantity `quantity`, outputs
/// and states `out`.
pub struct StateSpace {
    n: usize,
    m: usize,
    p: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    d: Vec<f64>,
    x0: Vec<f64>,
}

impl Block for StateSpace {
    fn init(&self, x: &mut [f64], _d: &mut [f64]) {
        x.copy_from_slice(&self.x0);
    }
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        for (i, yi) in y.iter_mut().enumerate().take(self.p) {
            let mut s = 0.0;
            for k in 0..self.n {
                s += self.c[i * self.n + k] * io.x[k];
            }
            for j in 0..self.m {
                s += self.d[i * self.m + j] * io.u[j];
            }
            *yi = s;
        }
    }
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        for (i, dxi) in dx.iter_mut().enumerate().take(self.n) {
            let mut s = 0.0;
            for k in 0..self.n {
                s += self.a[i * self.n + k] * io.x[k];
            }
            for j in 0..self.m {
                s += self.b[i * self.m + j] * io.u[j];
            }
            *dxi = s;
        }
    }
}

fn matrix(name: &str, t: &[Vec<f64>], rows: usize, cols: usize) -> ParamResult<Vec<f64>> {
    if t.len() != rows || t.iter().any(|r| r.len() != cols) {
        return Err(ParamError::new(
            name,
            format!(
                "must be {rows} x {cols}, got {} rows of lengths {:?}",
                t.len(),
                t.iter().map(|r| r.len()).collect::<Vec<_>>()
            ),
        ));
    }
    Ok(t.iter().flatten().copied().collect())
}

pub fn build_state_space(p: &Params) -> ParamResult<Built> {
    let (q, out) = in_out(p, "signal")?;
    let a = p.table("A", &[vec![-1.0]], "1/s", "state matrix (n x n)")?;
    let n = a.len();
    if n == 0 {
        return Err(ParamError::new("A", "needs at least one state"));
    }
    let a = matrix("A", &a, n, n)?;
    let b_unit = format!("{}/s", ratio_unit(out, q));
    let b = p.table("B", &[vec![1.0]], &b_unit, "input matrix (n x m)")?;
    let m = b.first().map_or(0, |r| r.len());
    if m == 0 {
        return Err(ParamError::new("B", "needs at least one input column"));
    }
    let b = matrix("B", &b, n, m)?;
    let c = p.table("C", &[vec![1.0]], "1", "output matrix (p x n)")?;
    let pp = c.len();
    if pp == 0 {
        return Err(ParamError::new("C", "needs at least one output row"));
    }
    let c = matrix("C", &c, pp, n)?;
    let d_unit = ratio_unit(out, q);
    let d = p.table("D", &vec![vec![0.0; m]; pp], &d_unit, "feedthrough (p x m)")?;
    let d = matrix("D", &d, pp, m)?;
    let x0 = p.list("x0", &vec![0.0; n], out.si_unit(), "initial state")?;
    if x0.len() != n {
        return Err(ParamError::new(
            "x0",
            format!("needs {n} values (one per state), got {}", x0.len()),
        ));
    }
    if a.iter()
        .chain(&b)
        .chain(&c)
        .chain(&d)
        .any(|v| !v.is_finite())
    {
        return Err(ParamError::general("state-space matrices must be finite"));
    }
    let mut spec = BlockSpec::new();
    for j in 0..m {
        let name = if m == 1 {
            "u".to_string()
        } else {
            format!("u{}", j + 1)
        };
        let direct = (0..pp).any(|i| d[i * m + j] != 0.0);
        spec = if direct {
            spec.input(name, q, format!("input {}", j + 1))
        } else {
            spec.input_lagged(name, q, format!("input {}", j + 1))
        };
    }
    for i in 0..pp {
        let name = if pp == 1 {
            "y".to_string()
        } else {
            format!("y{}", i + 1)
        };
        spec = spec.output(name, out, format!("output {}", i + 1));
    }
    for k in 0..n {
        spec = spec.state(format!("x{k}"), out);
    }
    Ok(Built::new(
        spec,
        StateSpace {
            n,
            m,
            p: pp,
            a,
            b,
            c,
            d,
            x0,
        },
    ))
}

/// Discrete transfer function in `z^-1`:
/// `a0 y(k) = b0 u(k) + b1 u(k-1) + ... - a1 y(k-1) - a2 y(k-2) - ...`
/// (`num` = [b0, b1, ...], `den` = [a0, a1, ...], a0 != 0), evaluated at t = 0, T, 2T, ...
/// and held. Discrete states `[y, u(k-1).., y(k-1)..]`, zero initial. The input is
/// direct iff b0 != 0. The default is a unit delay.
pub struct DiscreteTf {
    b: Vec<f64>,
    a: Vec<f64>,
}

impl Block for DiscreteTf {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.d[0];
    }
    fn update(&mut self, _t: f64, u: &[f64], _x: &mut [f64], d: &mut [f64]) {
        let nb = self.b.len() - 1;
        let na = self.a.len() - 1;
        let (uh, yh) = d[1..].split_at_mut(nb);
        let mut s = self.b[0] * u[0];
        for (b, u) in self.b[1..].iter().zip(uh.iter()) {
            s += b * u;
        }
        for (a, y) in self.a[1..].iter().zip(yh.iter()) {
            s -= a * y;
        }
        let y = s / self.a[0];
        if nb > 0 {
            uh.copy_within(0..nb - 1, 1);
            uh[0] = u[0];
        }
        if na > 0 {
            yh.copy_within(0..na - 1, 1);
            yh[0] = y;
        }
        d[0] = y;
    }
}

pub fn build_discrete_tf(p: &Params) -> ParamResult<Built> {
    let b = p.list(
        "num",
        &[0.0, 1.0],
        "1",
        "numerator b0, b1, ... in powers of z^-1",
    )?;
    let a = p.list(
        "den",
        &[1.0],
        "1",
        "denominator a0, a1, ... in powers of z^-1",
    )?;
    let ts = p.positive("sample_time", 1e-3, "s", "sample time")?;
    if b.is_empty() {
        return Err(ParamError::new("num", "needs at least one coefficient"));
    }
    if a.is_empty() || a[0] == 0.0 {
        return Err(ParamError::new(
            "den",
            "the first coefficient a0 must be non-zero",
        ));
    }
    let (q, out) = in_out(p, "signal")?;
    let spec = if b[0] != 0.0 {
        BlockSpec::new().input("u", q, "input")
    } else {
        BlockSpec::new().input_lagged("u", q, "input")
    };
    let nd = 1 + (b.len() - 1) + (a.len() - 1);
    Ok(Built::new(
        spec.output("y", out, "filtered output")
            .discrete_states(nd)
            .sampled(ts),
        DiscreteTf { b, a },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{self, Harness};
    use servoscope_engine::{BlockKind, ParamValue};

    fn kind(build: servoscope_engine::registry::BuildFn) -> BlockKind {
        BlockKind {
            name: "t",
            category: "control",
            summary: "",
            build,
        }
    }
    fn n(v: f64) -> ParamValue {
        ParamValue::Number(v)
    }
    fn l(v: &[f64]) -> ParamValue {
        ParamValue::List(v.to_vec())
    }

    #[test]
    fn integrator_quantities_are_a_derivative_relation() {
        let t = |v: &str| ParamValue::Text(v.into());
        let build = |q: &str, out: &str| {
            testkit::build(
                &kind(build_integrator),
                &[("quantity", t(q)), ("out", t(out))],
            )
        };
        for (q, out) in [
            ("velocity", "position"),
            ("angular_speed", "angle"),
            ("flow", "volume"),
            ("acceleration", "velocity"),
            ("signal", "pressure"),
            ("position", "signal"),
        ] {
            assert!(build(q, out).is_ok(), "{q} -> {out}");
        }
        // A torque integrates to an angular momentum, not a speed.
        let e = build("torque", "angular_speed").err().unwrap();
        assert!(e.contains("torque") && e.contains("angular_speed"), "{e}");
        let e = build("velocity", "angle").err().unwrap();
        assert!(e.contains("the rate of angle is angular_speed"), "{e}");
    }

    #[test]
    fn high_pass_step_response_decays_at_the_corner_frequency() {
        // gain (s/wc)/(s/wc + 1) on a unit step: y = gain exp(-wc t).
        let p = [("gain", n(2.0)), ("wc", n(50.0))];
        let mut h = Harness::new(testkit::build(&kind(build_high_pass), &p).unwrap());
        assert!((h.outputs(&[1.0])[0] - 2.0).abs() < 1e-12);
        h.run(0.02, 1e-5, &|_| vec![1.0]);
        let want = 2.0 * (-50.0 * 0.02_f64).exp();
        assert!(
            (h.outputs(&[1.0])[0] - want).abs() < 1e-8,
            "{:?}",
            h.outputs(&[1.0])
        );
    }

    #[test]
    fn first_order_lag_step_response() {
        let tau = 0.05;
        let b = testkit::build(
            &kind(build_first_order_lag),
            &[("tau", n(tau)), ("gain", n(2.0))],
        )
        .unwrap();
        assert!(!b.spec.inputs[0].direct);
        let mut h = Harness::new(b);
        for (t, y) in h.run(0.3, 1e-4, &|_| vec![1.0]) {
            let exact = 2.0 * (1.0 - (-t / tau).exp());
            assert!((y[0] - exact).abs() < 1e-9, "t={t}");
        }
        assert!(testkit::build(&kind(build_first_order_lag), &[("tau", n(0.0))]).is_err());
        assert!(testkit::build(&kind(build_first_order_lag), &[("tau", n(-1.0))]).is_err());
    }

    #[test]
    fn second_order_transfer_function_step_response() {
        let (wn, z) = (20.0f64, 0.3f64);
        let b = testkit::build(
            &kind(build_transfer_function),
            &[
                ("num", l(&[wn * wn])),
                ("den", l(&[1.0, 2.0 * z * wn, wn * wn])),
            ],
        )
        .unwrap();
        assert!(!b.spec.inputs[0].direct);
        assert_eq!(b.spec.states.len(), 2);
        let mut h = Harness::new(b);
        let wd = wn * (1.0 - z * z).sqrt();
        let phi = z.acos();
        for (t, y) in h.run(1.0, 1e-4, &|_| vec![1.0]) {
            let exact = 1.0 - (-z * wn * t).exp() / (1.0 - z * z).sqrt() * (wd * t + phi).sin();
            assert!((y[0] - exact).abs() < 1e-8, "t={t}: {} vs {exact}", y[0]);
        }
    }

    #[test]
    fn biproper_and_third_order_transfer_functions() {
        // (s + 2) / (s + 1): y = 2 - e^{-t}, direct
        let b = testkit::build(
            &kind(build_transfer_function),
            &[("num", l(&[1.0, 2.0])), ("den", l(&[1.0, 1.0]))],
        )
        .unwrap();
        assert!(b.spec.inputs[0].direct);
        let mut h = Harness::new(b);
        assert!((h.outputs(&[1.0])[0] - 1.0).abs() < 1e-12);
        for (t, y) in h.run(2.0, 1e-3, &|_| vec![1.0]) {
            assert!((y[0] - (2.0 - (-t).exp())).abs() < 1e-9);
        }
        // DDV spool: Kfs wn^2 / ((tau s + 1)(s^2 + 2 zeta wn s + wn^2)): DC gain Kfs
        let (kfs, wn, zeta, tau) = (5e-5, TAU * 25.0, 0.7, 1.0 / (TAU * 40.0));
        let den = [
            tau,
            1.0 + 2.0 * zeta * wn * tau,
            2.0 * zeta * wn + wn * wn * tau,
            wn * wn,
        ];
        let b = testkit::build(
            &kind(build_transfer_function),
            &[
                ("num", l(&[kfs * wn * wn])),
                ("den", l(&den)),
                ("quantity", ParamValue::Text("voltage".into())),
                ("out", ParamValue::Text("position".into())),
            ],
        )
        .unwrap();
        let mut h = Harness::new(b);
        let out = h.run(0.5, 1e-5, &|_| vec![10.0]);
        assert!((out.last().unwrap().1[0] - 10.0 * kfs).abs() < 1e-9);
        // states are of the size of the input, not 1e-7
        assert!(h.x.iter().any(|v| v.abs() > 1.0), "{:?}", h.x);
        // improper is rejected, naming num
        let e = testkit::build(
            &kind(build_transfer_function),
            &[("num", l(&[1.0, 0.0, 0.0])), ("den", l(&[1.0, 1.0]))],
        )
        .err()
        .unwrap();
        assert!(e.contains("num") && e.contains("improper"), "{e}");
    }

    #[test]
    fn limited_resettable_integrator() {
        let b = testkit::build(
            &kind(build_integrator),
            &[("upper", n(1.0)), ("reset_input", n(1.0)), ("x0", n(0.25))],
        )
        .unwrap();
        assert_eq!(b.spec.inputs.len(), 2);
        let mut h = Harness::new(b);
        let out = h.run(0.5, 1e-3, &|_| vec![1.0, 0.0]);
        assert!((out.last().unwrap().1[0] - 0.75).abs() < 1e-9);
        let out = h.run(1.0, 1e-3, &|_| vec![1.0, 0.0]);
        assert!((out.last().unwrap().1[0] - 1.0).abs() < 2e-3); // held at the limit
                                                                // reset: rising edge through 0.5 sets x0, held while high
        let out = h.run(1.2, 1e-3, &|t| vec![1.0, if t > 1.05 { 1.0 } else { 0.0 }]);
        assert!((out.last().unwrap().1[0] - 0.25).abs() < 1e-12);
        let out = h.run(1.5, 1e-3, &|_| vec![1.0, 0.0]);
        assert!((out.last().unwrap().1[0] - 0.55).abs() < 1e-6);
        assert!(testkit::build(
            &kind(build_integrator),
            &[("x0", n(5.0)), ("upper", n(1.0))]
        )
        .is_err());
    }

    #[test]
    fn state_space_discrete_tf_derivative_notch() {
        // double integrator with position output: x'' = u
        let b = testkit::build(
            &kind(build_state_space),
            &[
                ("A", ParamValue::Table(vec![vec![0.0, 1.0], vec![0.0, 0.0]])),
                ("B", ParamValue::Table(vec![vec![0.0], vec![1.0]])),
                ("C", ParamValue::Table(vec![vec![1.0, 0.0]])),
            ],
        )
        .unwrap();
        assert!(!b.spec.inputs[0].direct);
        let mut h = Harness::new(b);
        let out = h.run(1.0, 1e-3, &|_| vec![2.0]);
        assert!((out.last().unwrap().1[0] - 1.0).abs() < 1e-9);

        // y(k) = 0.5 y(k-1) + u(k): step response 1, 1.5, 1.75
        let b = testkit::build(
            &kind(build_discrete_tf),
            &[
                ("num", l(&[1.0])),
                ("den", l(&[1.0, -0.5])),
                ("sample_time", n(0.1)),
            ],
        )
        .unwrap();
        assert!(b.spec.inputs[0].direct);
        let mut h = Harness::new(b);
        let out = h.run(0.25, 0.05, &|_| vec![1.0]);
        let ys: Vec<f64> = out.iter().map(|(_, y)| y[0]).collect();
        assert_eq!(ys, vec![1.0, 1.0, 1.5, 1.5, 1.75]);

        let b = testkit::build(&kind(build_derivative), &[("tf", n(1e-3))]).unwrap();
        let mut h = Harness::new(b);
        let out = h.run(0.1, 1e-4, &|t| vec![3.0 * t]);
        assert!((out.last().unwrap().1[0] - 3.0).abs() < 1e-6);

        // notch: sine at the notch frequency is removed once transients decay
        let b = testkit::build(&kind(build_notch), &[("freq", n(10.0))]).unwrap();
        assert!(b.spec.inputs[0].direct);
        let mut h = Harness::new(b);
        let out = h.run(2.0, 1e-4, &|t| vec![(TAU * 10.0 * t).sin()]);
        let tail = out
            .iter()
            .filter(|(t, _)| *t > 1.5)
            .map(|(_, y)| y[0].abs())
            .fold(0.0, f64::max);
        assert!(tail < 1e-3, "{tail}");
    }
}
