//! Numerical linearisation of a compiled model at an operating point, and the Bode
//! response of the linear model: dx = A dx + B du, dy = C dx + D du, with
//! G(jw) = C (jwI - A)^-1 B + D.
//!
//! The Jacobians come from central differences with steps scaled by each state's and
//! each input's typical size. Discrete states are held at their current values, so a
//! sampled controller enters with its held output only: linearise continuous models.

use crate::freq::Frf;
use nalgebra::{Complex, DMatrix, DVector};
use serde::Serialize;
use servoscope_engine::compiled::Compiled;
use servoscope_engine::diagram::Simulation;
use servoscope_engine::error::{Error, Result};
use servoscope_engine::expr::Scope;
use servoscope_engine::model::Model;
use servoscope_engine::registry::Registry;
use servoscope_engine::simulate::{simulate, Inputs, RunSpec, Series};

/// Relative step of the central differences (about the cube root of the rounding error).
const REL_STEP: f64 = 1e-5;

/// A linear state-space model with the names of its states, inputs and outputs.
#[derive(Clone, Debug, Serialize)]
pub struct LinearModel {
    /// df/dx (n x n).
    #[serde(skip)]
    pub a: DMatrix<f64>,
    /// df/du (n x m).
    #[serde(skip)]
    pub b: DMatrix<f64>,
    /// dy/dx (p x n).
    #[serde(skip)]
    pub c: DMatrix<f64>,
    /// dy/du (p x m).
    #[serde(skip)]
    pub d: DMatrix<f64>,
    pub state_names: Vec<String>,
    pub input_names: Vec<String>,
    pub output_names: Vec<String>,
    /// The operating point: time, state and inputs.
    pub t: f64,
    pub x0: Vec<f64>,
    pub u0: Vec<f64>,
}

/// Evaluates f(t, x) and y(t, x) with the inputs `u`.
fn eval(
    model: &mut Compiled,
    t: f64,
    x: &[f64],
    u: &[f64],
    dx: &mut [f64],
    y: &mut [f64],
) -> Result<()> {
    for (k, &v) in u.iter().enumerate() {
        model.set_input(k, v);
    }
    model.derivatives(t, x, dx)?;
    for (j, o) in model.outputs().iter().enumerate() {
        y[j] = model.signal(o.slot);
    }
    Ok(())
}

/// Linearises `model` at (t, x0, u0): `u0` holds one value per root inport, in the
/// order of [`Compiled::inputs`]. The inputs are left at `u0` afterwards.
pub fn linearize(model: &mut Compiled, t: f64, x0: &[f64], u0: &[f64]) -> Result<LinearModel> {
    let (n, m, p) = (
        model.n_states(),
        model.inputs().len(),
        model.outputs().len(),
    );
    if x0.len() != n || u0.len() != m {
        return Err(Error::Usage(format!(
            "linearize: the model has {n} states and {m} inputs, the operating point gives {} and {}",
            x0.len(),
            u0.len()
        )));
    }
    let x_scale: Vec<f64> = model.state_scales().to_vec();
    let u_scale: Vec<f64> = model
        .inputs()
        .iter()
        .map(|i| i.quantity.typical_scale())
        .collect();
    let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
    let (mut yp, mut ym) = (vec![0.0; p], vec![0.0; p]);
    let mut a = DMatrix::zeros(n, n);
    let mut c = DMatrix::zeros(p, n);
    let mut x = x0.to_vec();
    for i in 0..n {
        let h = REL_STEP
            * x_scale
                .get(i)
                .copied()
                .unwrap_or(1.0)
                .abs()
                .max(x0[i].abs())
                .max(1e-12);
        x[i] = x0[i] + h;
        eval(model, t, &x, u0, &mut fp, &mut yp)?;
        x[i] = x0[i] - h;
        eval(model, t, &x, u0, &mut fm, &mut ym)?;
        x[i] = x0[i];
        for r in 0..n {
            a[(r, i)] = (fp[r] - fm[r]) / (2.0 * h);
        }
        for r in 0..p {
            c[(r, i)] = (yp[r] - ym[r]) / (2.0 * h);
        }
    }
    let mut b = DMatrix::zeros(n, m);
    let mut d = DMatrix::zeros(p, m);
    let mut u = u0.to_vec();
    for k in 0..m {
        let h = REL_STEP * u_scale[k].abs().max(u0[k].abs()).max(1e-12);
        u[k] = u0[k] + h;
        eval(model, t, x0, &u, &mut fp, &mut yp)?;
        u[k] = u0[k] - h;
        eval(model, t, x0, &u, &mut fm, &mut ym)?;
        u[k] = u0[k];
        for r in 0..n {
            b[(r, k)] = (fp[r] - fm[r]) / (2.0 * h);
        }
        for r in 0..p {
            d[(r, k)] = (yp[r] - ym[r]) / (2.0 * h);
        }
    }
    // leave the model evaluated at the operating point
    eval(model, t, x0, u0, &mut fp, &mut yp)?;
    Ok(LinearModel {
        a,
        b,
        c,
        d,
        state_names: model.state_names().to_vec(),
        input_names: model.inputs().iter().map(|i| i.name.clone()).collect(),
        output_names: model.outputs().iter().map(|o| o.name.clone()).collect(),
        t,
        x0: x0.to_vec(),
        u0: u0.to_vec(),
    })
}

/// How long a model is held at its operating point before it is linearised (s).
pub const SETTLE_TIME: f64 = 1.0;

/// `model` linearised where it comes to rest with its inports held constant: at their
/// defaults, or at the values of `at` (SI, by inport name). It is simulated for
/// [`SETTLE_TIME`] and linearised at the final state, from time zero.
pub fn linearize_settled(
    model: &Model,
    registry: &Registry,
    overrides: &Scope,
    sim: &Simulation,
    at: &Scope,
) -> Result<LinearModel> {
    let mut compiled = model.compile(registry, overrides)?;
    let mut u0: Vec<f64> = compiled.inputs().iter().map(|i| i.default).collect();
    for (name, v) in at {
        let i = compiled
            .inputs()
            .iter()
            .position(|p| &p.name == name)
            .ok_or_else(|| {
                let names: Vec<&str> = compiled.inputs().iter().map(|p| p.name.as_str()).collect();
                Error::Usage(format!(
                    "no inport '{name}' to hold (inports: {})",
                    names.join(", ")
                ))
            })?;
        u0[i] = *v;
    }
    let mut inputs = Inputs {
        series: u0
            .iter()
            .map(|v| Some(Series::new(vec![0.0, SETTLE_TIME], vec![*v, *v])))
            .collect(),
    };
    let spec = RunSpec {
        t_start: 0.0,
        t_end: SETTLE_TIME,
        output_times: Some(vec![SETTLE_TIME]),
        ..RunSpec::default()
    };
    let x0 = simulate(&mut compiled, sim, &mut inputs, &spec, &mut |_| true)?.final_state;
    let mut fresh = model.compile(registry, overrides)?;
    linearize(&mut fresh, 0.0, &x0, &u0)
}

/// Frequency response G_jk(j 2 pi f) from input `input` to output `output` of the
/// state-space model (A, B, C, D) at the frequencies `freq_hz`. Entries where
/// (jwI - A) is singular are NaN; out-of-range indices give an empty vector.
pub fn bode(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    d: &DMatrix<f64>,
    input: usize,
    output: usize,
    freq_hz: &[f64],
) -> Vec<Complex<f64>> {
    let n = a.nrows();
    if a.ncols() != n
        || b.nrows() != n
        || c.ncols() != n
        || input >= b.ncols()
        || output >= c.nrows()
    {
        return Vec::new();
    }
    let dk = d.get((output, input)).copied().unwrap_or(0.0);
    let bk: DVector<Complex<f64>> = b.column(input).map(|v| Complex::new(v, 0.0));
    let cj: Vec<Complex<f64>> = c
        .row(output)
        .iter()
        .map(|&v| Complex::new(v, 0.0))
        .collect();
    let a_c: DMatrix<Complex<f64>> = a.map(|v| Complex::new(-v, 0.0));
    freq_hz
        .iter()
        .map(|&f| {
            let w = 2.0 * std::f64::consts::PI * f;
            let mut m = a_c.clone();
            for i in 0..n {
                m[(i, i)] += Complex::new(0.0, w);
            }
            match m.lu().solve(&bk) {
                Some(z) => z.iter().zip(&cj).map(|(z, c)| z * c).sum::<Complex<f64>>() + dk,
                None => Complex::new(f64::NAN, f64::NAN),
            }
        })
        .collect()
}

/// Frequencies from `f_lo` to `f_hi` (Hz), `n` of them, log spaced.
pub fn log_frequencies(f_lo: f64, f_hi: f64, n: usize) -> Vec<f64> {
    if n == 0 || f_lo <= 0.0 || f_hi < f_lo || !f_hi.is_finite() {
        return Vec::new();
    }
    if n == 1 {
        return vec![f_lo];
    }
    let r = (f_hi / f_lo).ln();
    (0..n)
        .map(|k| f_lo * (r * k as f64 / (n - 1) as f64).exp())
        .collect()
}

impl LinearModel {
    /// Index of the named input.
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.input_names.iter().position(|n| n == name)
    }
    /// Index of the named output.
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.output_names.iter().position(|n| n == name)
    }
    /// Complex response from input `input` to output `output` at `freq_hz`.
    pub fn response(&self, input: usize, output: usize, freq_hz: &[f64]) -> Vec<Complex<f64>> {
        bode(&self.a, &self.b, &self.c, &self.d, input, output, freq_hz)
    }
    /// The same as a [`Frf`] (gain, unwrapped phase, coherence 1), for comparison with
    /// a measured response.
    pub fn frf(&self, input: usize, output: usize, freq_hz: &[f64]) -> Frf {
        Frf::from_complex(freq_hz, &self.response(input, output, freq_hz))
    }
    /// Eigenvalues of A (rad/s).
    pub fn poles(&self) -> Vec<Complex<f64>> {
        if self.a.nrows() == 0 {
            return Vec::new();
        }
        self.a.complex_eigenvalues().iter().copied().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bode_of_a_second_order_system_matches_the_transfer_function() {
        // x'' + 2 z wn x' + wn^2 x = wn^2 u, y = x
        let (wn, z) = (2.0 * std::f64::consts::PI * 10.0, 0.3);
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -wn * wn, -2.0 * z * wn]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, wn * wn]);
        let c = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
        let d = DMatrix::zeros(1, 1);
        let f = log_frequencies(0.1, 100.0, 31);
        let h = bode(&a, &b, &c, &d, 0, 0, &f);
        assert_eq!(h.len(), 31);
        for (f, h) in f.iter().zip(&h) {
            let s = Complex::new(0.0, 2.0 * std::f64::consts::PI * f);
            let g = Complex::new(wn * wn, 0.0) / (s * s + 2.0 * z * wn * s + wn * wn);
            assert!((h - g).norm() < 1e-9 * g.norm().max(1.0), "{f}: {h} vs {g}");
        }
        let r = Frf::from_complex(&f, &h);
        // resonance gain 1/(2 z sqrt(1-z^2)) and -180 deg at high frequency
        assert!(r.phase.last().unwrap() < &-170.0);
        assert!((r.phase[0]).abs() < 1.0);
        let lin = LinearModel {
            a: a.clone(),
            b,
            c,
            d,
            state_names: vec![],
            input_names: vec!["u".into()],
            output_names: vec!["y".into()],
            t: 0.0,
            x0: vec![],
            u0: vec![],
        };
        let poles = lin.poles();
        assert_eq!(poles.len(), 2);
        for p in poles {
            assert!((p.norm() - wn).abs() < 1e-6 && (p.re + z * wn).abs() < 1e-6);
        }
    }

    #[test]
    fn direct_feedthrough_and_bad_indices() {
        let a = DMatrix::from_row_slice(1, 1, &[-1.0]);
        let b = DMatrix::from_row_slice(1, 1, &[1.0]);
        let c = DMatrix::from_row_slice(1, 1, &[1.0]);
        let d = DMatrix::from_row_slice(1, 1, &[2.0]);
        let h = bode(&a, &b, &c, &d, 0, 0, &[0.0]);
        assert!((h[0] - Complex::new(3.0, 0.0)).norm() < 1e-12);
        assert!(bode(&a, &b, &c, &d, 1, 0, &[1.0]).is_empty());
        // a pure integrator at w = 0 is singular
        let h = bode(
            &DMatrix::zeros(1, 1),
            &b,
            &c,
            &DMatrix::zeros(1, 1),
            0,
            0,
            &[0.0, 1.0],
        );
        assert!(h[0].re.is_nan() && h[1].norm().is_finite());
        assert!(log_frequencies(0.0, 1.0, 5).is_empty());
    }
}
