//! The reference actuator (docs/reference_actuator.md) written out by hand: its
//! equations once, then run two ways. `run` steps them with RK4 in a loop of its own (figure 1's baseline, in
//! the forms of [`Form`]); `EquationsKernel` hands the same equations to the engine as its
//! kernel, so that the engine's own cost (driver, stepper, caches, event functions) shows
//! apart from the blocks'. Bench code only: the engine never uses it.

use servoscope_engine::kernel::{Blocks, Kernel};
use servoscope_engine::Series;

/// The actuator's parameters (SI units).
#[derive(Clone, Copy)]
pub struct Params {
    ps: f64,
    beta: f64,
    dp_tr: f64,
    /// `Cd sqrt(2/rho)`
    k: f64,
    w: f64,
    kfs: f64,
    wn: f64,
    zeta: f64,
    tau_p: f64,
    u_max: f64,
    kp: f64,
    ap: f64,
    v0: f64,
    m: f64,
    b: f64,
}

impl Params {
    /// The reference values. `opaque`: known only at run time, as the engine's parameters
    /// are (fits change them); otherwise constants the compiler may fold.
    #[inline(always)]
    pub fn nominal(opaque: bool) -> Self {
        let values = [
            6.895e6, 850.0, 1.2e9, 0.67, 1.0e3, 4.0e-3, 5.0e-5, 25.0, 0.7, 40.0, 10.0, 4000.0,
            1.3e-3, 8.0e-5, 20.0, 800.0,
        ];
        let values = if opaque {
            std::hint::black_box(values)
        } else {
            values
        };
        let [ps, rho, beta, cd, dp_tr, w, kfs, f_n, zeta, f_p, u_max, kp, ap, v0, m, b] = values;
        let pi = std::f64::consts::PI;
        Params {
            ps,
            beta,
            dp_tr,
            k: cd * (2.0 / rho).sqrt(),
            w,
            kfs,
            wn: 2.0 * pi * f_n,
            zeta,
            tau_p: 1.0 / (2.0 * pi * f_p),
            u_max,
            kp,
            ap,
            v0,
            m,
            b,
        }
    }

    /// The state at rest: force motor F, spool xv and its velocity, chamber pressures
    /// pa and pb, piston x and v.
    fn initial(&self) -> [f64; 7] {
        [0.0, 0.0, 0.0, self.ps / 2.0, self.ps / 2.0, 0.0, 0.0]
    }

    /// The state derivatives at `s` for the command `x_cmd`, and the controller's output.
    #[inline(always)]
    fn rhs(&self, x_cmd: f64, s: &[f64; 7]) -> ([f64; 7], f64) {
        let p = self;
        let orifice = |a: f64, dp: f64| p.k * a * dp / (dp * dp + p.dp_tr * p.dp_tr).sqrt().sqrt();
        let u = (p.kp * (x_cmd - s[5])).clamp(-p.u_max, p.u_max);
        let (xv, pa, pb) = (s[1], s[3], s[4]);
        let a = p.w * xv.abs();
        let (qa, qb) = if xv >= 0.0 {
            (orifice(a, p.ps - pa), -orifice(a, pb))
        } else {
            (-orifice(a, pa), orifice(a, p.ps - pb))
        };
        let dx = [
            (u - s[0]) / p.tau_p,
            s[2],
            p.wn * p.wn * (p.kfs * s[0] - xv) - 2.0 * p.zeta * p.wn * s[2],
            p.beta / (p.v0 + p.ap * s[5]) * (qa - p.ap * s[6]),
            p.beta / (p.v0 - p.ap * s[5]) * (qb + p.ap * s[6]),
            s[6],
            (p.ap * (pa - pb) - p.b * s[6]) / p.m,
        ];
        (dx, u)
    }
}

/// How the stepping loop sees the equations.
#[derive(Clone, Copy, PartialEq)]
pub enum Form {
    /// Inlined into the loop, the parameters folded into them as constants.
    Folded,
    /// Inlined, the parameters known only at run time (as the engine's are: fits change
    /// them).
    Opaque,
    /// Behind a function call the compiler cannot see through, as a model is to its
    /// solver; parameters as `Opaque`.
    Called,
}

/// RK4 at the fixed step `h` from 0 to `t_end`, the command read by linear interpolation;
/// the piston position at every millisecond. The parameters are the nominal ones.
#[inline(always)]
pub fn run(form: Form, x_cmd: &mut Series, t_end: f64, h: f64) -> Vec<f64> {
    let p = Params::nominal(form != Form::Folded);
    let inline = |xc: f64, s: &[f64; 7]| p.rhs(xc, s).0;
    let called: &dyn Fn(f64, &[f64; 7]) -> [f64; 7] = std::hint::black_box(&inline);
    let f = |xc: f64, s: &[f64; 7]| {
        if form == Form::Called {
            called(xc, s)
        } else {
            inline(xc, s)
        }
    };
    let mut s = p.initial();
    let steps = (t_end / h).round() as usize;
    let per_sample = (1e-3 / h).round() as usize;
    let mut out = Vec::with_capacity(steps / per_sample + 1);
    out.push(s[5]);
    for i in 0..steps {
        let t = i as f64 * h;
        let (x0, xm, x1) = (x_cmd.at(t), x_cmd.at(t + 0.5 * h), x_cmd.at(t + h));
        let k1 = f(x0, &s);
        let s2: [f64; 7] = std::array::from_fn(|j| s[j] + 0.5 * h * k1[j]);
        let k2 = f(xm, &s2);
        let s3: [f64; 7] = std::array::from_fn(|j| s[j] + 0.5 * h * k2[j]);
        let k3 = f(xm, &s3);
        let s4: [f64; 7] = std::array::from_fn(|j| s[j] + h * k3[j]);
        let k4 = f(x1, &s4);
        for j in 0..7 {
            s[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        }
        if (i + 1) % per_sample == 0 {
            out.push(s[5]);
        }
    }
    out
}

/// The same equations as the engine's kernel for `models/ddv_actuator.ron` (its plan is
/// the generated kernel's): the fastest evaluation the engine could be given, so a run
/// with it is the floor of the engine's own cost. It writes the signals the model
/// records (x, xv, pa, pb, u), those the end stops read (piston force, x, v), and the
/// end stops' event functions while the piston is free (the sweep never reaches a stop).
pub struct EquationsKernel(pub Params);

/// The command's place in the signal buffer (the plan's `controller` input).
const X_CMD: usize = 14;
/// The end stops at +-0.05 m, with the mass block's contact tolerance.
const STOP: f64 = 0.05 + 1e-10;

impl Kernel for EquationsKernel {
    fn plan(&self) -> &'static str {
        super::ddv_kernel::PLAN
    }

    fn eval(&self, _: &Blocks, _: f64, x: &[f64], _: &[f64], s: &mut [f64], dx: &mut [f64]) {
        // The model's states in the order of this file: spool (F, xv, vs; the spool
        // block keeps kfs F, in m, where this file keeps F, in V), cylinder (pa, pb),
        // piston (x, v).
        let x: &[f64; 7] = x.try_into().expect("7 states");
        let (d, u) = self.0.rhs(s[X_CMD], x);
        dx.copy_from_slice(&d);
        let p = &self.0;
        // controller u, spool xv, cylinder pa pb f, piston x v, sensor x
        for (i, v) in [
            (0, u),
            (1, x[1]),
            (8, x[3]),
            (9, x[4]),
            (10, p.ap * (x[3] - x[4])),
            (11, x[5]),
            (12, x[6]),
            (13, x[5]),
        ] {
            s[i] = v;
        }
    }

    fn crossings(&self, _: &Blocks, _: f64, x: &[f64], _: &[f64], _: &[f64], g: &mut [f64]) {
        g[0] = STOP - x[5];
        g[1] = x[5] + STOP;
    }
}
