//! Translational mass (piston, rod and load) with its optional effects.

use super::backlash::dead_zone;
use super::{read_lugre, read_stribeck, LuGre, Stribeck};
use servoscope_engine::{
    Block, BlockKind, BlockSpec, Built, Io, ParamError, ParamResult, Params, Quantity,
};

/// `|x_min|`, `|x_max|` at or beyond this mean "no end stop".
const NO_STOP: f64 = 1e30;
/// Spring rate used for `play > 0` when no `k_a` is given (docs/effects.md `backlash`).
const BACKLASH_K: f64 = 1e8;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Friction {
    None,
    Stribeck(Stribeck),
    LuGre(LuGre),
}

/// Rod-to-load attachment: spring `k`, damper `c`, dead zone `play` on the deflection.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Link {
    k: f64,
    c: f64,
    play: f64,
}

impl Link {
    /// Force the rod exerts on the load, for deflection `dx = x_rod - x_load` and
    /// relative velocity `dv`. With play the spring and the damper act only in contact.
    #[inline]
    fn force(&self, dx: f64, dv: f64) -> f64 {
        if self.play <= 0.0 {
            return self.k * dx + self.c * dv;
        }
        if dx.abs() <= self.play {
            return 0.0;
        }
        self.k * dead_zone(dx, self.play) + self.c * dv
    }
}

/// How far (m) the rod may pass a stop before the impact fires: a rod resting exactly on
/// a stop with a near-zero force would otherwise re-trigger the impact on round-off
/// (1e-15 m) at the same instant for ever.
const CONTACT_TOL: f64 = 1e-10;

/// Translational mass of the piston, rod and load (docs/reference_actuator.md
/// piston and load; Hussain's mass-spring-damper with LuGre; docs/effects.md
/// `stribeck_friction`, `lugre_friction`, `attachment_compliance`, `backlash`).
///
/// Rigid (`k_a = 0`): `m dv/dt = f + f_ext - b v - F_f(v)`, `dx/dt = v`.
///
/// Compliant (`k_a > 0`, Di Rito et al.): rod mass `m_r = rod_fraction m` driven by
/// `f`, load mass `m_l = (1 - rod_fraction) m`, joined by `F_s = k_a dz(x_r - x_l) +
/// c_a (v_r - v_l)` with `c_a = 2 zeta_a sqrt(k_a m_l)`; `dz` is the dead zone of
/// half-width `play` (backlash; spring and damper act only in contact):
/// `m_r dv_r/dt = f - F_f(v_r) - F_s`, `m_l dv_l/dt = F_s + f_ext - b v_l`.
/// `play > 0` with `k_a = 0` uses `k_a = 1e8` N/m (docs/effects.md `backlash`).
///
/// Friction on the rod, `friction` =
/// - `"none"`: `F_f = 0`;
/// - `"stribeck"`: `F_f = (Fc + (Fs - Fc) exp(-(v/vs)^2)) tanh(v/v_eps)`;
/// - `"lugre"`: `dz/dt = v - sigma0 |v| z / g(v)`, `F_f = sigma0 z + sigma1 dz/dt`
///   (bristle state `z`).
///
/// End stops on the rod (`x_min`, `x_max`; `|value| >= 1e30` = none): zero crossing
/// `x_max + 1e-10 m - x` (resp. `x - x_min + 1e-10 m`) locates the impact; there `x` is
/// clamped, `v = 0`, and if the net rod force pushes into the stop the rod is held
/// (discrete mode) with `dx/dt = dv/dt = 0`. While held, the zero crossing is the net
/// force itself; when it reverses the rod is released. No chattering: the held rod has
/// no dynamics.
///
/// States `x`, `v` (+ `x_load`, `v_load` if compliant, + `z` for LuGre); 1 discrete
/// state (stop mode); 2 zero crossings when a stop exists.
pub struct Mass {
    /// Rigid: the whole mass; compliant: the rod mass.
    m_rod: f64,
    m_load: f64,
    b: f64,
    friction: Friction,
    link: Option<Link>,
    x0: f64,
    x_min: Option<f64>,
    x_max: Option<f64>,
    /// Index of the LuGre state `z`.
    iz: usize,
}

/// What one evaluation gives.
struct Accel {
    /// Net force on the rod (N) and its acceleration when free.
    f_net: f64,
    a_rod: f64,
    /// Load acceleration (compliant only).
    a_load: f64,
    /// Bristle rate (LuGre only).
    dz: f64,
}

impl Mass {
    #[inline(always)]
    fn eval(&self, u: &[f64], x: &[f64]) -> Accel {
        let (f, f_ext) = (u[0], u[1]);
        let v = x[1];
        let (ff, dz) = match self.friction {
            Friction::None => (0.0, 0.0),
            Friction::Stribeck(s) => (s.force(v), 0.0),
            Friction::LuGre(l) => l.eval(v, x[self.iz]),
        };
        match self.link {
            None => {
                let f_net = f + f_ext - self.b * v - ff;
                Accel {
                    f_net,
                    a_rod: f_net / self.m_rod,
                    a_load: 0.0,
                    dz,
                }
            }
            Some(link) => {
                let fs = link.force(x[0] - x[2], v - x[3]);
                let f_net = f - ff - fs;
                Accel {
                    f_net,
                    a_rod: f_net / self.m_rod,
                    a_load: (fs + f_ext - self.b * x[3]) / self.m_load,
                    dz,
                }
            }
        }
    }
}

impl Block for Mass {
    fn init(&self, x: &mut [f64], d: &mut [f64]) {
        x[0] = self.x0;
        if self.link.is_some() {
            x[2] = self.x0;
        }
        d[0] = 0.0;
    }

    #[inline(always)]
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.x[0];
        y[1] = io.x[1];
    }

    #[inline(always)]
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let a = self.eval(io.u, io.x);
        if io.d[0] != 0.0 {
            dx[0] = 0.0;
            dx[1] = 0.0;
        } else {
            dx[0] = io.x[1];
            dx[1] = a.a_rod;
        }
        if self.link.is_some() {
            dx[2] = io.x[3];
            dx[3] = a.a_load;
        }
        if let Friction::LuGre(_) = self.friction {
            dx[self.iz] = if io.d[0] != 0.0 { 0.0 } else { a.dz };
        }
    }

    #[inline(always)]
    fn zero_crossings(&self, io: &Io, g: &mut [f64]) {
        if g.is_empty() {
            return;
        }
        let mode = io.d[0];
        let f_net = if mode != 0.0 {
            self.eval(io.u, io.x).f_net
        } else {
            0.0
        };
        g[0] = match self.x_max {
            None => 1.0,
            Some(_) if mode > 0.0 => f_net,
            Some(xm) => xm + CONTACT_TOL - io.x[0],
        };
        g[1] = match self.x_min {
            None => 1.0,
            Some(_) if mode < 0.0 => -f_net,
            Some(xm) => io.x[0] - xm + CONTACT_TOL,
        };
    }

    fn on_zero_crossing(&mut self, k: usize, _t: f64, u: &[f64], x: &mut [f64], d: &mut [f64]) {
        let (stop, dir) = match k {
            0 => (self.x_max, 1.0),
            _ => (self.x_min, -1.0),
        };
        let Some(xs) = stop else { return };
        if d[0] == dir {
            // Held at this stop: release once the net force pulls away.
            if dir * self.eval(u, x).f_net < 0.0 {
                d[0] = 0.0;
            }
        } else if d[0] == 0.0 && dir * (x[0] - xs) >= 0.0 {
            // Impact: clamp, stop, and hold if the force keeps pushing.
            x[0] = xs;
            x[1] = 0.0;
            if dir * self.eval(u, x).f_net > 0.0 {
                d[0] = dir;
            }
        }
    }
}

/// The end stops given as `(name, value)` (`|value| >= 1e30` = none), checked to be
/// ordered around the initial position `x0`.
pub(crate) fn end_stops(
    (lo_name, lo): (&str, f64),
    (hi_name, hi): (&str, f64),
    (x0_name, x0): (&str, f64),
) -> ParamResult<(Option<f64>, Option<f64>)> {
    let lo = (lo > -NO_STOP).then_some(lo);
    let hi = (hi < NO_STOP).then_some(hi);
    if let (Some(lo), Some(hi)) = (lo, hi) {
        if lo >= hi {
            return Err(ParamError::new(
                hi_name,
                format!("must be > {lo_name} = {lo}, got {hi}"),
            ));
        }
    }
    if lo.is_some_and(|lo| x0 < lo) || hi.is_some_and(|hi| x0 > hi) {
        return Err(ParamError::new(
            x0_name,
            format!("must lie between the end stops {lo_name} and {hi_name}"),
        ));
    }
    Ok((lo, hi))
}

impl Mass {
    /// A rigid body without friction: `m dv/dt = f + f_ext - b v`, with optional stops
    /// (the rotational inertia is this body with angle, speed and torques).
    pub(crate) fn rigid(m: f64, b: f64, x0: f64, stops: (Option<f64>, Option<f64>)) -> Mass {
        Mass {
            m_rod: m,
            m_load: 0.0,
            b,
            friction: Friction::None,
            link: None,
            x0,
            x_min: stops.0,
            x_max: stops.1,
            iz: 2,
        }
    }
}

fn build(p: &Params) -> ParamResult<Built> {
    let m = p.positive("m", 20.0, "kg", "moving mass (piston, rod and load)")?;
    let b = p.non_negative("b", 800.0, "N s/m", "viscous friction coefficient")?;
    let x0 = p.number("x0", 0.0, "m", "initial position")?;
    let kind = p.choice(
        "friction",
        "none",
        &["none", "stribeck", "lugre"],
        "friction on the rod: none, stribeck or lugre",
    )?;
    let curve = read_stribeck(p)?;
    let lugre = read_lugre(p, curve, m, kind == "lugre")?;
    let k_a = p.non_negative("k_a", 0.0, "N/m", "attachment stiffness (0 = rigid)")?;
    let rod_fraction = p.number_in(
        "rod_fraction",
        0.1,
        (0.0, 1.0),
        "1",
        "share of the mass on the rod side of a compliant attachment",
    )?;
    let zeta_a = p.non_negative("zeta_a", 0.05, "1", "damping ratio of the attachment")?;
    let play = p.non_negative("play", 0.0, "m", "half-width of the attachment's play")?;
    let x_min = p.number("x_min", -NO_STOP, "m", "lower end stop (<= -1e30: none)")?;
    let x_max = p.number("x_max", NO_STOP, "m", "upper end stop (>= 1e30: none)")?;

    let (x_min, x_max) = end_stops(("x_min", x_min), ("x_max", x_max), ("x0", x0))?;
    let k_a = if play > 0.0 && k_a == 0.0 {
        BACKLASH_K
    } else {
        k_a
    };
    let link = if k_a > 0.0 {
        if rod_fraction <= 0.0 || rod_fraction >= 1.0 {
            return Err(ParamError::new(
                "rod_fraction",
                format!("must be in (0, 1) with a compliant attachment, got {rod_fraction}"),
            ));
        }
        let m_load = (1.0 - rod_fraction) * m;
        Some(Link {
            k: k_a,
            c: 2.0 * zeta_a * (k_a * m_load).sqrt(),
            play,
        })
    } else {
        None
    };
    let friction = match kind.as_str() {
        "stribeck" => Friction::Stribeck(curve),
        "lugre" => Friction::LuGre(lugre),
        _ => Friction::None,
    };
    let (m_rod, m_load) = if link.is_some() {
        (rod_fraction * m, (1.0 - rod_fraction) * m)
    } else {
        (m, 0.0)
    };

    let mut spec = BlockSpec::new()
        .input_lagged("f", Quantity::Force, "actuator force on the rod")
        .input_lagged(
            "f_ext",
            Quantity::Force,
            "external load force, positive along +x",
        )
        .output("x", Quantity::Position, "rod position")
        .output("v", Quantity::Velocity, "rod velocity")
        .state("x", Quantity::Position)
        .state("v", Quantity::Velocity)
        .discrete_states(1);
    if link.is_some() {
        spec = spec
            .state("x_load", Quantity::Position)
            .state("v_load", Quantity::Velocity);
    }
    let iz = spec.states.len();
    if let Friction::LuGre(_) = friction {
        spec = spec.state("z", Quantity::Position);
    }
    if x_min.is_some() || x_max.is_some() {
        spec = spec.zero_crossings(2);
    }
    Ok(Built::new(
        spec,
        Mass {
            m_rod,
            m_load,
            b,
            friction,
            link,
            x0,
            x_min,
            x_max,
            iz,
        },
    ))
}

pub const MASS: BlockKind = BlockKind {
    name: "mass",
    category: "mechanical",
    summary:
        "Translational mass: viscous, Stribeck/LuGre friction, compliance, backlash, end stops",
    build,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{build as tk_build, Harness};
    use servoscope_engine::ParamValue;

    fn text(s: &str) -> ParamValue {
        ParamValue::Text(s.into())
    }

    #[test]
    fn defaults_are_rigid_and_stopless() {
        let b = tk_build(&MASS, &[]).unwrap();
        assert_eq!(b.spec.states.len(), 2);
        assert_eq!(b.spec.zero_crossings, 0);
        assert!(b.spec.inputs.iter().all(|p| !p.direct));
    }

    #[test]
    fn viscous_steady_velocity() {
        let mut h = Harness::new(tk_build(&MASS, &[]).unwrap());
        let out = h.run(0.3, 1e-4, &|_| vec![600.0, 200.0]);
        let v = out.last().unwrap().1[1];
        assert!((v - 1.0).abs() < 1e-4, "{v}");
        // First order with time constant m/b = 25 ms.
        let (t, y) = &out[249];
        let want = 1.0 - (-t / 0.025).exp();
        assert!((y[1] - want).abs() < 1e-6, "{} vs {want}", y[1]);
    }

    #[test]
    fn end_stop_at_analytic_time_then_release() {
        let p = [
            ("b", 0.0.into()),
            ("x_max", 0.01.into()),
            ("x_min", (-0.02).into()),
        ];
        let mut h = Harness::new(tk_build(&MASS, &p).unwrap());
        let u = |t: f64| vec![if t < 0.2 { 100.0 } else { -100.0 }, 0.0];
        let dt = 1e-4;
        let out = h.run(0.3, dt, &u);
        let t_hit = out.iter().find(|(_, y)| y[0] >= 0.01).unwrap().0;
        let t_analytic = (2.0 * 20.0 * 0.01 / 100.0_f64).sqrt();
        assert!(
            (t_hit - t_analytic).abs() <= dt + 1e-12,
            "{t_hit} vs {t_analytic}"
        );
        for (t, y) in &out {
            if *t >= t_hit && *t < 0.2 {
                assert_eq!(y[0], 0.01, "t {t}");
                assert_eq!(y[1], 0.0, "t {t}");
            }
        }
        // Released when the force reverses: x = x_max - F (t - 0.2)^2 / 2m.
        let (t, y) = out.last().unwrap();
        let want = 0.01 - 100.0 * (t - 0.2) * (t - 0.2) / 40.0;
        assert!((y[0] - want).abs() < 2e-4, "{} vs {want}", y[0]);
        assert!(y[1] < 0.0);
    }

    #[test]
    fn rod_resting_on_its_stop_stays_there_until_the_force_pulls_it_away() {
        use servoscope_engine::expr::Scope;
        use servoscope_engine::Model;
        use servoscope_engine::{load::parse_diagram, simulate, Inputs, RunSpec, Series};
        // At rest on x_min = 0 while f = -sin(2 pi t) pushes into the stop (t < 0.5 s),
        // then pulled away: with m = 1 kg and s = t - 0.5, x = s/tau - sin(tau s)/tau^2.
        let text = r#"(
            inports: [(name: "f", quantity: force)],
            blocks: {
                "load": (kind: "constant", params: {"value": 0.0, "quantity": "force"}),
                "m": (kind: "mass", params: {"m": 1.0, "b": 0.0, "x_min": 0.0, "x_max": 1.0}),
            },
            wires: [(from: "f", to: ["m.f"]), (from: "load.y", to: ["m.f_ext"])],
            outports: [(name: "x", from: "m.x")],
        )"#;
        let model = Model::from_diagram(parse_diagram(text, "rest.ron").unwrap());
        let mut c = model.compile(&crate::registry(), &Scope::new()).unwrap();
        let tau = std::f64::consts::TAU;
        let t: Vec<f64> = (0..=4000).map(|i| i as f64 * 2.5e-4).collect();
        let f: Vec<f64> = t.iter().map(|t| -(tau * t).sin()).collect();
        let mut inputs = Inputs::none(&c);
        inputs.series[0] = Some(Series::new(t.clone(), f));
        let mut sim = model.diagram.simulation.clone();
        sim.rtol = 1e-9;
        sim.atol = 1e-12;
        let spec = RunSpec {
            t_start: 0.0,
            t_end: 0.75,
            output_times: Some(t[..=3000].to_vec()),
            ..RunSpec::default()
        };
        let tr = simulate(&mut c, &sim, &mut inputs, &spec, &mut |_| true).unwrap();
        let x = tr.channel("x").unwrap();
        for (t, x) in tr.time.iter().zip(x) {
            let s = (t - 0.5).max(0.0);
            let want = s / tau - (tau * s).sin() / (tau * tau);
            assert!((x - want).abs() < 1e-6, "t {t}: x {x} vs {want}");
        }
    }

    #[test]
    fn stribeck_mass_slides_at_coulomb() {
        let p = [("friction", text("stribeck")), ("b", 1000.0.into())];
        let mut h = Harness::new(tk_build(&MASS, &p).unwrap());
        let out = h.run(0.2, 1e-6, &|_| vec![200.0, 0.0]);
        // Steady: F = Fc + b v.
        let v = out.last().unwrap().1[1];
        assert!((v - 0.1).abs() < 1e-4, "{v}");
    }

    #[test]
    fn lugre_stiction_then_breakaway() {
        let fs = 150.0;
        let p = [
            ("friction", text("lugre")),
            ("fc", 100.0.into()),
            ("fs", fs.into()),
            ("vs", 1e-3.into()),
            ("sigma0", 1e6.into()),
        ];
        let mut h = Harness::new(tk_build(&MASS, &p).unwrap());
        assert_eq!(h.built.spec.states.len(), 3);
        // A slow ramp (LuGre's break-away force falls with the force rate).
        let (rate, dt) = (5.0, 2e-4); // N/s, s
        let out = h.run(1.2 * fs / rate, dt, &move |t| vec![rate * t, 0.0]);
        let at = |f: f64| &out[((f / rate) / dt).round() as usize - 1].1;
        // Below Fs: pre-sliding only (bristle deflection z ~ F/sigma0 plus a little creep).
        let below = at(0.9 * fs);
        assert!(below[0].abs() < 3.0 * fs / 1e6, "x {}", below[0]);
        assert!(below[1].abs() < 1e-4, "v {}", below[1]);
        // Break-away near Fs.
        let t_break = out.iter().find(|(_, y)| y[1] > 1e-3).unwrap().0;
        let f_break = rate * t_break;
        assert!((f_break - fs).abs() < 0.1 * fs, "break-away at {f_break} N");
        // Well above: sliding, metres-per-second scale rather than microns.
        assert!(at(1.15 * fs)[1] > 0.05, "v {}", at(1.15 * fs)[1]);
    }

    #[test]
    fn compliant_attachment_deflection() {
        let p = [("k_a", 1e6.into())];
        let mut h = Harness::new(tk_build(&MASS, &p).unwrap());
        assert_eq!(h.built.spec.states.len(), 4);
        h.run(0.5, 1e-5, &|_| vec![800.0, 0.0]);
        let x = h.x.clone();
        assert!((x[1] - 1.0).abs() < 1e-4, "rod velocity {}", x[1]);
        assert!((x[3] - 1.0).abs() < 1e-4, "load velocity {}", x[3]);
        assert!(
            (x[0] - x[2] - 800.0 / 1e6).abs() < 1e-7,
            "deflection {}",
            x[0] - x[2]
        );
        // With play, the deflection grows by the play.
        let p = [("k_a", 1e6.into()), ("play", 1e-4.into())];
        let mut h = Harness::new(tk_build(&MASS, &p).unwrap());
        h.run(0.5, 1e-5, &|_| vec![800.0, 0.0]);
        let x = h.x.clone();
        assert!(
            (x[0] - x[2] - 800.0 / 1e6 - 1e-4).abs() < 1e-7,
            "deflection {}",
            x[0] - x[2]
        );
    }

    #[test]
    fn compliant_rod_held_at_stop_while_load_rings() {
        let p = [
            ("k_a", 1e6.into()),
            ("b", 0.0.into()),
            ("x_max", 1e-3.into()),
        ];
        let mut h = Harness::new(tk_build(&MASS, &p).unwrap());
        let out = h.run(0.2, 1e-5, &|_| vec![500.0, 0.0]);
        let (_, y) = out.last().unwrap();
        assert_eq!(y[0], 1e-3);
        assert_eq!(y[1], 0.0);
        assert_eq!(h.d[0], 1.0);
        // With no load force the load rings down (damped by c_a) to the relaxed spring.
        assert!((h.x[2] - 1e-3).abs() < 1e-4, "load at {}", h.x[2]);
    }

    #[test]
    fn validation() {
        assert!(tk_build(&MASS, &[("m", 0.0.into())]).is_err());
        assert!(tk_build(&MASS, &[("b", (-1.0).into())]).is_err());
        assert!(tk_build(&MASS, &[("x_min", 0.1.into()), ("x_max", 0.0.into())]).is_err());
        assert!(tk_build(&MASS, &[("x_max", 0.01.into()), ("x0", 0.02.into())]).is_err());
        assert!(tk_build(&MASS, &[("friction", text("coulomb"))]).is_err());
        assert!(tk_build(&MASS, &[("k_a", 1e6.into()), ("rod_fraction", 1.0.into())]).is_err());
    }
}
