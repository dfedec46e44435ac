//! Four-way (4/3) valves: the metering bridge shared by the DDV four-way valve, the
//! switching 4/3 directional valve and the Hopsan-style 4/3 servo valve.

use super::orifice::{edge_params, Law, OrificeLaw};
use servoscope_engine::{
    Block, BlockKind, BlockSpec, Built, Io, ParamError, ParamResult, Params, Quantity,
};

/// Opening areas of the four metering edges of a 4/3 valve (m^2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeAreas {
    pub pa: f64,
    pub pb: f64,
    pub at: f64,
    pub bt: f64,
}

/// The metering bridge: four orifices P->A, B->T, P->B, A->T, each with
/// [`OrificeLaw::flow`]. Writes `[qa, qb, qp, qt]` into `y[..4]`:
///
/// `Q_PA = orifice(A_PA, ps - pa)`, `Q_BT = orifice(A_BT, pb - pt)`,
/// `Q_PB = orifice(A_PB, ps - pb)`, `Q_AT = orifice(A_AT, pa - pt)`;
/// `qa = Q_PA - Q_AT` (into line A), `qb = Q_PB - Q_BT` (into line B),
/// `qp = Q_PA + Q_PB` (drawn from P), `qt = Q_AT + Q_BT` (into T).
#[inline(always)]
pub fn bridge(law: &OrificeLaw, a: EdgeAreas, ps: f64, pt: f64, pa: f64, pb: f64, y: &mut [f64]) {
    let q_pa = if a.pa > 0.0 {
        law.flow(a.pa, ps - pa)
    } else {
        0.0
    };
    let q_bt = if a.bt > 0.0 {
        law.flow(a.bt, pb - pt)
    } else {
        0.0
    };
    let q_pb = if a.pb > 0.0 {
        law.flow(a.pb, ps - pb)
    } else {
        0.0
    };
    let q_at = if a.at > 0.0 {
        law.flow(a.at, pa - pt)
    } else {
        0.0
    };
    y[0] = q_pa - q_at;
    y[1] = q_pb - q_bt;
    y[2] = q_pa + q_pb;
    y[3] = q_at + q_bt;
}

fn bridge_ports(spec: BlockSpec) -> BlockSpec {
    spec.input("ps", Quantity::Pressure, "supply pressure at port P")
        .input("pt", Quantity::Pressure, "return pressure at port T")
        .input("pa", Quantity::Pressure, "pressure in line A")
        .input("pb", Quantity::Pressure, "pressure in line B")
        .output("qa", Quantity::Flow, "flow into line A")
        .output("qb", Quantity::Flow, "flow into line B")
        .output("qp", Quantity::Flow, "flow drawn from P")
        .output("qt", Quantity::Flow, "flow into T")
}

/// The bridge's port pressures `(ps, pt, pa, pb)`, inputs 1 to 4 of every 4/3 valve.
#[inline(always)]
fn bridge_pressures(u: &[f64]) -> (f64, f64, f64, f64) {
    (u[1], u[2], u[3], u[4])
}

// ---------------------------------------------------------------------------------------

/// Four-way spool valve driven by the spool position (the DDV's metering bridge).
///
/// Edge areas with `lap = x_ul - x_ol`:
/// `A_PA = A_BT = w max(xv + lap, 0)`, `A_PB = A_AT = w max(lap - xv, 0)`;
/// flows by [`bridge`]. With `x_ol = x_ul = 0` this is the critically centred valve of
/// docs/reference_actuator.md (Hussain thesis ch. 3); `x_ol` is docs/effects.md
/// `spool_overlap` (dead zone), `x_ul` its `spool_underlap` (null leakage).
/// `re_t > 0` selects the Reynolds-dependent Cd of its `laminar_orifice`
/// (Di Rito et al.) with `Re = 2 rho |Q| / (mu w)`, each edge solved implicitly.
pub struct FourWayValve {
    law: OrificeLaw,
    w: f64,
    lap: f64,
}

impl Block for FourWayValve {
    #[inline(always)]
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let xv = io.u[0];
        let (ps, pt, pa, pb) = bridge_pressures(io.u);
        let open_ab = self.w * (xv + self.lap).max(0.0);
        let open_ba = self.w * (self.lap - xv).max(0.0);
        let a = EdgeAreas {
            pa: open_ab,
            bt: open_ab,
            pb: open_ba,
            at: open_ba,
        };
        bridge(&self.law, a, ps, pt, pa, pb, y);
    }
}

fn build_four_way(p: &Params) -> ParamResult<Built> {
    let (cd, rho, dp_tr) = edge_params(p)?;
    let w = p.positive(
        "w",
        4e-3,
        "m",
        "area gradient (opening area per spool travel)",
    )?;
    let x_ol = p.non_negative("x_ol", 0.0, "m", "spool overlap (dead zone)")?;
    let x_ul = p.non_negative("x_ul", 0.0, "m", "spool underlap (null leakage)")?;
    if x_ol > 0.0 && x_ul > 0.0 {
        return Err(ParamError::new(
            "x_ul",
            "a spool has either overlap (x_ol) or underlap (x_ul), not both: set one to 0",
        ));
    }
    let re_t = p.non_negative(
        "re_t",
        0.0,
        "1",
        "transition Reynolds number of a Reynolds-dependent Cd (0 = constant Cd)",
    )?;
    let mu = p.positive("mu", 0.0128, "Pa s", "dynamic viscosity (re_t > 0)")?;
    let law = if re_t > 0.0 {
        Law::Reynolds {
            re_t,
            re_per_flow: 2.0 * rho / (mu * w),
        }
    } else {
        Law::Turbulent
    };
    let spec = bridge_ports(BlockSpec::new().input("xv", Quantity::Position, "spool position"));
    Ok(Built::new(
        spec,
        FourWayValve {
            law: OrificeLaw::new(cd, rho, dp_tr, law),
            w,
            lap: x_ul - x_ol,
        },
    ))
}

pub const FOUR_WAY_VALVE: BlockKind = BlockKind {
    name: "four_way_valve",
    category: "hydraulic",
    summary:
        "Four-way spool valve (metering bridge) with overlap/underlap and Reynolds-dependent Cd",
    build: build_four_way,
};

// ---------------------------------------------------------------------------------------

/// 4/3 directional (switching) valve with a first-order spool travel. The command `s`
/// is -1 for P->B/A->T, 0 for the centre and +1 for P->A/B->T, clamped to [-1, 1].
///
/// `tau ds/dt = clamp(s, -1, 1) - xs`; with `o = 1 - |xs|` the centre opening,
/// `A_PA = A_BT = a_max max(xs, 0) + c_p a_max o`, `A_PB = A_AT = a_max max(-xs, 0) + ...`
/// where the centre type sets which edges are open at rest: `closed` (none), `open` (all
/// four) or `float` (A->T and B->T). Edge flows by the shared orifice law.
pub struct DirectionalValve43 {
    law: OrificeLaw,
    a_max: f64,
    tau: f64,
    xs0: f64,
    centre_p: f64,
    centre_t: f64,
}

impl Block for DirectionalValve43 {
    fn init(&self, x: &mut [f64], _d: &mut [f64]) {
        x[0] = self.xs0;
    }
    #[inline(always)]
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let (ps, pt, pa, pb) = bridge_pressures(io.u);
        let xs = io.x[0].clamp(-1.0, 1.0);
        let o = 1.0 - xs.abs();
        let pos = self.a_max * xs.max(0.0);
        let neg = self.a_max * (-xs).max(0.0);
        let a = EdgeAreas {
            pa: pos + self.centre_p * self.a_max * o,
            pb: neg + self.centre_p * self.a_max * o,
            at: neg + self.centre_t * self.a_max * o,
            bt: pos + self.centre_t * self.a_max * o,
        };
        bridge(&self.law, a, ps, pt, pa, pb, y);
        y[4] = io.x[0];
    }
    #[inline(always)]
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let (s, xs) = (io.u[0], io.x[0]);
        dx[0] = (s.clamp(-1.0, 1.0) - xs) / self.tau;
    }
}

fn build_dir43(p: &Params) -> ParamResult<Built> {
    let (cd, rho, dp_tr) = edge_params(p)?;
    let a_max = p.positive("a_max", 1e-5, "m^2", "area of a fully open edge")?;
    let tau = p.positive("tau", 0.01, "s", "switching time constant")?;
    let center = p.choice(
        "center",
        "closed",
        &["closed", "open", "float"],
        "edges open at the centre: closed (none), open (all), float (A->T, B->T)",
    )?;
    let xs0 = p.number_in(
        "xs0",
        0.0,
        (-1.0, 1.0),
        "1",
        "initial normalised spool position",
    )?;
    let (centre_p, centre_t) = match center.as_str() {
        "open" => (1.0, 1.0),
        "float" => (0.0, 1.0),
        _ => (0.0, 0.0),
    };
    let command = "switching command: -1 P->B/A->T, 0 centre, +1 P->A/B->T";
    let spec = bridge_ports(BlockSpec::new().input_lagged("s", Quantity::Signal, command))
        .output("xs", Quantity::Signal, "normalised spool position")
        .state("xs", Quantity::Signal);
    Ok(Built::new(
        spec,
        DirectionalValve43 {
            law: OrificeLaw::new(cd, rho, dp_tr, Law::Turbulent),
            a_max,
            tau,
            xs0,
            centre_p,
            centre_t,
        },
    ))
}

pub const DIRECTIONAL_VALVE_43: BlockKind = BlockKind {
    name: "directional_valve_43",
    category: "hydraulic",
    summary: "4/3 directional switching valve, command s in {-1, 0, 1}, first-order travel",
    build: build_dir43,
};

// ---------------------------------------------------------------------------------------

/// Hopsan-style 4/3 servo valve (Hopsan `Hydraulic43Valve`, docs/sources.md):
/// the four-way bridge with its own second-order spool (states: its position and
/// velocity).
///
/// Spool: target `x_vmax clamp(xv_ref, -1, 1)` through
/// `1 / (1 + (2 delta_h/omega_h) s + s^2/omega_h^2)`; output clamped to `+-x_vmax`.
/// Areas (a positive `x_*` is overlap, a negative one underlap):
/// `A_PA = f_pa pi d max(xv - x_pa, 0)`, `A_PB = f_pb pi d max(-xv - x_pb, 0)`,
/// `A_AT = f_at pi d max(-xv - x_at, 0)`, `A_BT = f_bt pi d max(xv - x_bt, 0)`.
/// Each edge uses the shared orifice law with `Cd = c_q` (Hopsan's exact square root,
/// regularised by `dp_tr`). The parameters keep Hopsan's names.
pub struct ServoValve43 {
    law: OrificeLaw,
    grad: [f64; 4],
    lap: [f64; 4],
    x_vmax: f64,
    omega_h: f64,
    delta_h: f64,
}

impl Block for ServoValve43 {
    #[inline(always)]
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let (ps, pt, pa, pb) = bridge_pressures(io.u);
        let xv = io.x[0].clamp(-self.x_vmax, self.x_vmax);
        let a = EdgeAreas {
            pa: self.grad[0] * (xv - self.lap[0]).max(0.0),
            pb: self.grad[1] * (-xv - self.lap[1]).max(0.0),
            at: self.grad[2] * (-xv - self.lap[2]).max(0.0),
            bt: self.grad[3] * (xv - self.lap[3]).max(0.0),
        };
        bridge(&self.law, a, ps, pt, pa, pb, y);
        y[4] = xv;
    }
    #[inline(always)]
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let (xv_ref, xv, vv) = (io.u[0], io.x[0], io.x[1]);
        let target = self.x_vmax * xv_ref.clamp(-1.0, 1.0);
        let w = self.omega_h;
        dx[0] = vv;
        dx[1] = w * w * (target - xv) - 2.0 * self.delta_h * w * vv;
    }
}

fn build_servo43(p: &Params) -> ParamResult<Built> {
    let c_q = p.positive("c_q", 0.67, "1", "flow coefficient of every edge")?;
    let rho = p.positive("rho", 890.0, "kg/m^3", "oil density")?;
    let dp_tr = p.positive(
        "dp_tr",
        1e3,
        "Pa",
        "pressure drop where the law turns from laminar to turbulent",
    )?;
    let d = p.positive("d", 0.01, "m", "spool diameter")?;
    let mut grad = [0.0; 4];
    let fractions = [
        ("f_pa", "fraction of the circumference opening P->A"),
        ("f_pb", "fraction of the circumference opening P->B"),
        ("f_at", "fraction of the circumference opening A->T"),
        ("f_bt", "fraction of the circumference opening B->T"),
    ];
    for (g, (name, about)) in grad.iter_mut().zip(fractions) {
        *g = p.number_in(name, 1.0, (0.0, 1.0), "1", about)? * std::f64::consts::PI * d;
    }
    let mut lap = [0.0; 4];
    let laps = [
        ("x_pa", "overlap of edge P->A (< 0: underlap)"),
        ("x_pb", "overlap of edge P->B (< 0: underlap)"),
        ("x_at", "overlap of edge A->T (< 0: underlap)"),
        ("x_bt", "overlap of edge B->T (< 0: underlap)"),
    ];
    for (l, (name, about)) in lap.iter_mut().zip(laps) {
        *l = p.number(name, 0.0, "m", about)?;
    }
    let x_vmax = p.positive("x_vmax", 0.01, "m", "largest spool displacement")?;
    let omega_h = p.positive("omega_h", 200.0, "rad/s", "spool natural frequency")?;
    let delta_h = p.positive("delta_h", 1.0, "1", "spool damping ratio")?;
    let command = "normalised spool command, -1..1";
    let spec = bridge_ports(BlockSpec::new().input_lagged("xv_ref", Quantity::Signal, command))
        .output("xv", Quantity::Position, "spool position")
        .state("xv", Quantity::Position)
        .state("vv", Quantity::Velocity);
    Ok(Built::new(
        spec,
        ServoValve43 {
            law: OrificeLaw::new(c_q, rho, dp_tr, Law::Turbulent),
            grad,
            lap,
            x_vmax,
            omega_h,
            delta_h,
        },
    ))
}

pub const SERVO_VALVE_43: BlockKind = BlockKind {
    name: "servo_valve_43",
    category: "hydraulic",
    summary: "Hopsan-style 4/3 servo valve: four-way bridge with second-order spool, xv_ref -1..1",
    build: build_servo43,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{build as tk_build, Harness};
    use servoscope_engine::ParamValue;

    const PS: f64 = 6.895e6;

    /// The formulas of docs/reference_actuator.md, written out independently.
    fn reference(xv: f64, pa: f64, pb: f64) -> (f64, f64) {
        let orifice = |a: f64, dp: f64| {
            0.67 * a * (2.0_f64 / 850.0).sqrt() * dp / (dp * dp + 1e3_f64 * 1e3).powf(0.25)
        };
        let a = 4e-3 * xv.abs();
        if xv >= 0.0 {
            (orifice(a, PS - pa), -orifice(a, pb - 0.0))
        } else {
            (-orifice(a, pa - 0.0), orifice(a, PS - pb))
        }
    }

    #[inline(always)]
    fn eval(h: &Harness, xv: f64, pa: f64, pb: f64) -> Vec<f64> {
        h.outputs(&[xv, PS, 0.0, pa, pb])
    }

    #[test]
    fn zero_lap_matches_reference() {
        let h = Harness::new(tk_build(&FOUR_WAY_VALVE, &[]).unwrap());
        let points = [
            (2.5e-4, 3.0e6, 3.9e6),
            (-1.0e-4, 3.4e6, 3.5e6),
            (5.0e-4, 6.894e6, 1.0),
            (-5.0e-4, 0.5, 6.8e6),
            (1e-6, PS / 2.0, PS / 2.0),
            (3e-4, 7.5e6, -2e5), // reverse flow through P->A edge
        ];
        for (xv, pa, pb) in points {
            let y = eval(&h, xv, pa, pb);
            let (qa, qb) = reference(xv, pa, pb);
            let tol = 1e-12 * (qa.abs() + qb.abs()) + 1e-20;
            assert!(
                (y[0] - qa).abs() <= tol,
                "qa {xv} {pa} {pb}: {} vs {qa}",
                y[0]
            );
            assert!(
                (y[1] - qb).abs() <= tol,
                "qb {xv} {pa} {pb}: {} vs {qb}",
                y[1]
            );
        }
        // At null, zero-lap: nothing flows.
        assert_eq!(eval(&h, 0.0, 1e6, 5e6), vec![0.0; 4]);
        // Bookkeeping: qp - qt = qa + qb.
        let y = eval(&h, 2e-4, 3e6, 4e6);
        assert!((y[2] - y[3] - y[0] - y[1]).abs() < 1e-18);
    }

    #[test]
    fn overlap_dead_zone() {
        let h = Harness::new(tk_build(&FOUR_WAY_VALVE, &[("x_ol", 5e-5.into())]).unwrap());
        for xv in [-5e-5, -2e-5, 0.0, 3e-5, 5e-5] {
            assert_eq!(eval(&h, xv, 2e6, 4e6), vec![0.0; 4], "xv {xv}");
        }
        // Past the overlap it behaves like the zero-lap valve shifted by x_ol.
        let zl = Harness::new(tk_build(&FOUR_WAY_VALVE, &[]).unwrap());
        let y = eval(&h, 1.5e-4, 2e6, 4e6);
        let y0 = eval(&zl, 1.0e-4, 2e6, 4e6);
        for k in 0..4 {
            assert!((y[k] - y0[k]).abs() <= 1e-12 * y0[k].abs());
        }
    }

    #[test]
    fn underlap_null_flow() {
        let x_ul = 2e-5;
        let h = Harness::new(tk_build(&FOUR_WAY_VALVE, &[("x_ul", x_ul.into())]).unwrap());
        let y = eval(&h, 0.0, PS / 2.0, PS / 2.0);
        let q_edge = 0.67 * 4e-3 * x_ul * (2.0_f64 / 850.0).sqrt() * (PS / 2.0)
            / ((PS / 2.0) * (PS / 2.0) + 1e6_f64).powf(0.25);
        assert!(y[0].abs() < 1e-18 && y[1].abs() < 1e-18);
        assert!((y[2] - 2.0 * q_edge).abs() < 1e-12 * q_edge);
        assert!((y[3] - 2.0 * q_edge).abs() < 1e-12 * q_edge);
        // Inside the underlap the flow gain is about twice the zero-lap one.
        let zl = Harness::new(tk_build(&FOUR_WAY_VALVE, &[]).unwrap());
        let g_ul = eval(&h, 1e-6, PS / 2.0, PS / 2.0)[0] / 1e-6;
        let g_zl = eval(&zl, 1e-6, PS / 2.0, PS / 2.0)[0] / 1e-6;
        assert!((g_ul / g_zl - 2.0).abs() < 0.01, "{}", g_ul / g_zl);
    }

    #[test]
    fn lap_validation() {
        assert!(tk_build(
            &FOUR_WAY_VALVE,
            &[("x_ol", 1e-5.into()), ("x_ul", 1e-5.into())]
        )
        .is_err());
        assert!(tk_build(&FOUR_WAY_VALVE, &[("x_ol", (-1e-5).into())]).is_err());
        assert!(tk_build(&FOUR_WAY_VALVE, &[("w", 0.0.into())]).is_err());
    }

    #[test]
    fn reynolds_valve_reduces_small_openings_most() {
        let lam = Harness::new(tk_build(&FOUR_WAY_VALVE, &[("re_t", 1000.0.into())]).unwrap());
        let zl = Harness::new(tk_build(&FOUR_WAY_VALVE, &[]).unwrap());
        let ratio =
            |xv: f64| eval(&lam, xv, PS / 2.0, PS / 2.0)[0] / eval(&zl, xv, PS / 2.0, PS / 2.0)[0];
        let small = ratio(1e-6);
        let large = ratio(5e-4);
        assert!(
            small < large && large <= 1.0 && large > 0.95,
            "{small} {large}"
        );
    }

    #[test]
    fn directional_valve_switches() {
        let b = tk_build(&DIRECTIONAL_VALVE_43, &[("tau", 0.01.into())]).unwrap();
        let mut h = Harness::new(b);
        let u = |_t: f64| vec![1.0, PS, 0.0, 1e6, 1e6];
        assert_eq!(h.outputs(&u(0.0))[0], 0.0);
        h.run(0.01, 1e-4, &u);
        let xs = h.outputs(&u(0.0))[4];
        assert!((xs - (1.0 - (-1.0_f64).exp())).abs() < 1e-6, "{xs}");
        h.run(0.1, 1e-4, &u);
        let y = h.outputs(&u(0.0));
        assert!(y[0] > 0.0 && y[1] < 0.0);
        let open = Harness::new(
            tk_build(
                &DIRECTIONAL_VALVE_43,
                &[("center", ParamValue::Text("open".into()))],
            )
            .unwrap(),
        );
        let y = open.outputs(&u(0.0));
        assert!(y[2] > 0.0 && y[3] > 0.0);
    }

    #[test]
    fn servo_valve_spool_and_overlap() {
        let p = [
            ("x_pa", 1e-4.into()),
            ("x_pb", 1e-4.into()),
            ("x_at", 1e-4.into()),
            ("x_bt", 1e-4.into()),
        ];
        let mut h = Harness::new(tk_build(&SERVO_VALVE_43, &p).unwrap());
        let u = |_t: f64| vec![0.5, 2e7, 1e5, 1e6, 1e6];
        h.run(0.1, 1e-5, &u);
        let y = h.outputs(&u(0.0));
        // Critically damped 2nd order at 200 rad/s: after 0.1 s, 1-(1+20)e^-20 of target.
        assert!((y[4] - 0.005).abs() < 1e-8, "{}", y[4]);
        let k = 0.67 * std::f64::consts::PI * 0.01 * (0.005 - 1e-4) * (2.0_f64 / 890.0).sqrt();
        let dp = 2e7 - 1e6;
        let want = k * dp / (dp * dp + 1e6_f64).powf(0.25);
        assert!((y[0] - want).abs() < 1e-6 * want, "{} vs {want}", y[0]);
        // Inside the overlap nothing flows.
        let h0 = Harness::new(tk_build(&SERVO_VALVE_43, &p).unwrap());
        assert_eq!(h0.outputs(&u(0.0))[..4], [0.0; 4]);
    }
}
