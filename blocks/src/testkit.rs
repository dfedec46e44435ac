//! Test harness for single blocks: builds a block from parameters and integrates it
//! alone with classical RK4, feeding inputs from a closure. Sampled blocks are updated
//! at their hits, `EveryStep` blocks after every step; zero crossings are applied at the
//! end of the step in which they change sign (good enough at small dt).

use indexmap::IndexMap;
use servoscope_engine::expr::Scope;
use servoscope_engine::{BlockKind, Built, Io, ParamValue, Params, SampleTime};

/// Builds `kind` with `params` (SI numbers or expressions).
pub fn build(kind: &BlockKind, params: &[(&str, ParamValue)]) -> Result<Built, String> {
    let values: IndexMap<String, ParamValue> = params
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    let scope = Scope::new();
    let p = Params::new(&values, &scope);
    let built = (kind.build)(&p).map_err(|e| format!("{:?}: {}", e.param, e.message))?;
    let unknown = p.unknown();
    if !unknown.is_empty() {
        return Err(format!("unknown parameters {unknown:?}"));
    }
    Ok(built)
}

/// A running single block.
pub struct Harness {
    pub built: Built,
    pub t: f64,
    pub x: Vec<f64>,
    pub d: Vec<f64>,
    next_hit: f64,
}

impl Harness {
    pub fn new(built: Built) -> Self {
        let mut x = vec![0.0; built.spec.states.len()];
        let mut d = vec![0.0; built.spec.discrete_states];
        built.block.init(&mut x, &mut d);
        Harness {
            built,
            t: 0.0,
            x,
            d,
            next_hit: 0.0,
        }
    }

    /// Outputs at the current state for inputs `u`.
    pub fn outputs(&self, u: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.built.spec.outputs.len()];
        self.built.block.outputs(
            &Io {
                t: self.t,
                u,
                x: &self.x,
                d: &self.d,
            },
            &mut y,
        );
        y
    }

    fn deriv(&self, t: f64, x: &[f64], u: &[f64]) -> Vec<f64> {
        let mut dx = vec![0.0; x.len()];
        self.built.block.derivatives(
            &Io {
                t,
                u,
                x,
                d: &self.d,
            },
            &mut dx,
        );
        dx
    }

    fn crossings(&self, u: &[f64]) -> Vec<f64> {
        let mut g = vec![0.0; self.built.spec.zero_crossings];
        self.built.block.zero_crossings(
            &Io {
                t: self.t,
                u,
                x: &self.x,
                d: &self.d,
            },
            &mut g,
        );
        g
    }

    /// One RK4 step of size `h` with inputs held from `u(t)` at each stage time.
    pub fn step(&mut self, h: f64, u: &dyn Fn(f64) -> Vec<f64>) {
        if let SampleTime::Discrete(period) = self.built.spec.sample_time {
            if self.t >= self.next_hit - 1e-12 {
                let ut = u(self.t);
                self.built
                    .block
                    .update(self.t, &ut, &mut self.x, &mut self.d);
                self.next_hit += period;
            }
        }
        let g0 = self.crossings(&u(self.t));
        let n = self.x.len();
        if n > 0 {
            let t = self.t;
            let k1 = self.deriv(t, &self.x, &u(t));
            let x2: Vec<f64> = (0..n).map(|i| self.x[i] + 0.5 * h * k1[i]).collect();
            let k2 = self.deriv(t + 0.5 * h, &x2, &u(t + 0.5 * h));
            let x3: Vec<f64> = (0..n).map(|i| self.x[i] + 0.5 * h * k2[i]).collect();
            let k3 = self.deriv(t + 0.5 * h, &x3, &u(t + 0.5 * h));
            let x4: Vec<f64> = (0..n).map(|i| self.x[i] + h * k3[i]).collect();
            let k4 = self.deriv(t + h, &x4, &u(t + h));
            for i in 0..n {
                self.x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        self.t += h;
        let ut = u(self.t);
        let g1 = self.crossings(&ut);
        for k in 0..g0.len() {
            if (g0[k] < 0.0) != (g1[k] < 0.0) {
                self.built
                    .block
                    .on_zero_crossing(k, self.t, &ut, &mut self.x, &mut self.d);
            }
        }
        if self.built.spec.sample_time == SampleTime::EveryStep {
            self.built
                .block
                .update(self.t, &ut, &mut self.x, &mut self.d);
        }
    }

    /// Runs to `t_end` with step `h`, returning `(t, outputs)` after every step.
    pub fn run(&mut self, t_end: f64, h: f64, u: &dyn Fn(f64) -> Vec<f64>) -> Vec<(f64, Vec<f64>)> {
        let mut out = Vec::new();
        while self.t < t_end - 1e-12 {
            self.step(h, u);
            out.push((self.t, self.outputs(&u(self.t))));
        }
        out
    }
}
