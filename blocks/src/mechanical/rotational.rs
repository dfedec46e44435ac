//! Rotational mechanics: inertia, torsion spring, gear and torque source. Angles rad,
//! speeds rad/s, torques N m.

use super::mass::{end_stops, Mass};
use servoscope_engine::{
    Block, BlockKind, BlockSpec, Built, Io, ParamError, ParamResult, Params, Quantity,
};

/// `|theta_min|`, `|theta_max|` at or beyond this mean "no stop".
const NO_STOP: f64 = 1e30;

/// Rotating inertia with viscous friction and optional stops:
///
/// `J domega/dt = t + t_load - b omega`, `dtheta/dt = omega`.
///
/// The stops behave as the mass's end stops: the impact is located, the shaft stops
/// there and is held while the net torque pushes into the stop. This is the mass block
/// with angle for position and torque for force.
fn build_inertia(p: &Params) -> ParamResult<Built> {
    let j = p.positive("j", 0.01, "kg m^2", "moment of inertia")?;
    let b = p.non_negative("b", 0.0, "N m s/rad", "viscous friction coefficient")?;
    let theta0 = p.number("theta0", 0.0, "rad", "initial angle")?;
    let omega0 = p.number("omega0", 0.0, "rad/s", "initial speed")?;
    let lo = p.number("theta_min", -NO_STOP, "rad", "lower stop (<= -1e30: none)")?;
    let hi = p.number("theta_max", NO_STOP, "rad", "upper stop (>= 1e30: none)")?;
    let stops = end_stops(("theta_min", lo), ("theta_max", hi), ("theta0", theta0))?;
    if stops != (None, None) && omega0 != 0.0 {
        return Err(ParamError::new(
            "omega0",
            "must be 0 with stops (a shaft starting between stops starts at rest)",
        ));
    }
    let mut spec = BlockSpec::new()
        .input_lagged("t", Quantity::Torque, "driving torque")
        .input_lagged(
            "t_load",
            Quantity::Torque,
            "load torque, positive along +theta",
        )
        .output("theta", Quantity::Angle, "shaft angle")
        .output("omega", Quantity::AngularSpeed, "shaft speed")
        .state("theta", Quantity::Angle)
        .state("omega", Quantity::AngularSpeed)
        .discrete_states(1);
    if stops != (None, None) {
        spec = spec.zero_crossings(2);
    }
    Ok(Built::new(
        spec,
        Inertia {
            body: Mass::rigid(j, b, theta0, stops),
            omega0,
        },
    ))
}

/// The rigid body of [`build_inertia`] and its initial speed.
pub struct Inertia {
    body: Mass,
    omega0: f64,
}

impl Block for Inertia {
    fn init(&self, x: &mut [f64], d: &mut [f64]) {
        self.body.init(x, d);
        x[1] = self.omega0;
    }
    #[inline(always)]
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        self.body.outputs(io, y);
    }
    #[inline(always)]
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        self.body.derivatives(io, dx);
    }
    fn zero_crossings(&self, io: &Io, g: &mut [f64]) {
        self.body.zero_crossings(io, g);
    }
    fn on_zero_crossing(&mut self, k: usize, t: f64, u: &[f64], x: &mut [f64], d: &mut [f64]) {
        self.body.on_zero_crossing(k, t, u, x, d);
    }
}

pub const INERTIA: BlockKind = BlockKind {
    name: "inertia",
    category: "mechanical",
    summary: "Rotating inertia J domega/dt = t + t_load - b omega, optional stops",
    build: build_inertia,
};

/// Torsion spring between two shafts: `t = k (theta1 - theta2) + c (omega1 - omega2)`,
/// the torque that pulls shaft 1 back towards shaft 2 (subtract on 1, add on 2).
pub struct TorsionSpring {
    k: f64,
    c: f64,
}

impl Block for TorsionSpring {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let (theta1, theta2, omega1, omega2) = (io.u[0], io.u[1], io.u[2], io.u[3]);
        y[0] = self.k * (theta1 - theta2) + self.c * (omega1 - omega2);
    }
}

fn build_torsion_spring(p: &Params) -> ParamResult<Built> {
    let k = p.non_negative("k", 1e3, "N m/rad", "torsional stiffness")?;
    let c = p.non_negative("c", 0.0, "N m s/rad", "torsional damping")?;
    let spec = BlockSpec::new()
        .input("theta1", Quantity::Angle, "angle of shaft 1")
        .input("theta2", Quantity::Angle, "angle of shaft 2")
        .input("omega1", Quantity::AngularSpeed, "speed of shaft 1")
        .input("omega2", Quantity::AngularSpeed, "speed of shaft 2")
        .output(
            "t",
            Quantity::Torque,
            "torque pulling shaft 1 towards shaft 2",
        );
    Ok(Built::new(spec, TorsionSpring { k, c }))
}

pub const TORSION_SPRING: BlockKind = BlockKind {
    name: "torsion_spring",
    category: "mechanical",
    summary: "Torsion spring and damper t = k (theta1 - theta2) + c (omega1 - omega2)",
    build: build_torsion_spring,
};

/// Gear of ratio `n` from the input shaft (a) to the output shaft (b):
/// `omega_b = omega_a / n`; the torque the output shaft takes, `t_b`, loads the input
/// shaft with `t_a = t_b / (n eta)` while power flows from a to b (`t_b omega_b > 0`)
/// and `t_a = t_b eta / n` when it flows back. Lossless with `eta = 1`.
pub struct Gear {
    n: f64,
    eta: f64,
}

impl Block for Gear {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let (omega_a, t_b) = (io.u[0], io.u[1]);
        let omega_b = omega_a / self.n;
        let loss = if t_b * omega_b > 0.0 {
            1.0 / self.eta
        } else {
            self.eta
        };
        y[0] = omega_b;
        y[1] = t_b / self.n * loss;
    }
}

fn build_gear(p: &Params) -> ParamResult<Built> {
    let n = p.number(
        "ratio",
        1.0,
        "1",
        "speed ratio omega_a / omega_b (< 0 reverses)",
    )?;
    if n == 0.0 {
        return Err(ParamError::new("ratio", "must not be 0"));
    }
    let eta = p.number_in("eta", 1.0, (1e-3, 1.0), "1", "efficiency")?;
    let spec = BlockSpec::new()
        .input("omega_a", Quantity::AngularSpeed, "input shaft speed")
        .input("t_b", Quantity::Torque, "torque the output shaft takes")
        .output("omega_b", Quantity::AngularSpeed, "output shaft speed")
        .output(
            "t_a",
            Quantity::Torque,
            "torque the gear takes from the input shaft",
        );
    Ok(Built::new(spec, Gear { n, eta }))
}

pub const GEAR: BlockKind = BlockKind {
    name: "gear",
    category: "mechanical",
    summary: "Gear ratio n: omega_b = omega_a / n, t_a = t_b / (n eta)",
    build: build_gear,
};

/// Torque source: `t = t0`, or `t = t0 + u` with a command input (`input = 1`), as
/// Hopsan's MechanicTorqueTransformer.
pub struct TorqueSource {
    t0: f64,
    input: bool,
}

impl Block for TorqueSource {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let u = if self.input { io.u[0] } else { 0.0 };
        y[0] = self.t0 + u;
    }
}

fn build_torque_source(p: &Params) -> ParamResult<Built> {
    let t0 = p.number("t", 0.0, "N m", "constant torque (added to the input)")?;
    let input = p.flag("input", false, "the torque has a command input u")?;
    let mut spec = BlockSpec::new();
    if input {
        spec = spec.input("u", Quantity::Torque, "commanded torque");
    }
    spec = spec.output("t", Quantity::Torque, "torque");
    if !input {
        spec = spec.constant();
    }
    Ok(Built::new(spec, TorqueSource { t0, input }))
}

pub const TORQUE_SOURCE: BlockKind = BlockKind {
    name: "torque_source",
    category: "mechanical",
    summary: "Torque source t = t0 (+ a command input u)",
    build: build_torque_source,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{build as tk_build, Harness};

    #[test]
    fn inertia_spins_up_to_the_viscous_speed() {
        // J domega/dt = T - b omega: omega = T/b (1 - exp(-b t / J)).
        let (j, b, torque) = (0.5, 0.2, 3.0);
        let p = [("j", j.into()), ("b", b.into())];
        let mut h = Harness::new(tk_build(&INERTIA, &p).unwrap());
        h.run(2.0, 1e-4, &move |_| vec![torque, 0.0]);
        let y = h.outputs(&[torque, 0.0]);
        let tau = j / b;
        let omega = torque / b * (1.0 - (-2.0 / tau).exp());
        let theta = torque / b * (2.0 - tau * (1.0 - (-2.0 / tau).exp()));
        assert!((y[1] - omega).abs() < 1e-9 * omega, "{} vs {omega}", y[1]);
        assert!((y[0] - theta).abs() < 1e-9 * theta, "{} vs {theta}", y[0]);
    }

    #[test]
    fn inertia_on_a_torsion_spring_oscillates_at_sqrt_k_over_j() {
        use servoscope_engine::expr::Scope;
        use servoscope_engine::{load::parse_diagram, simulate, Inputs, Model, RunSpec};
        // J theta'' = -k theta - c theta' from theta0: a damped cosine.
        let (j, k, c, theta0): (f64, f64, f64, f64) = (0.02, 8.0, 0.01, 0.1);
        let text = format!(
            r#"(
            blocks: {{
                "shaft": (kind: "inertia", params: {{"j": {j}, "theta0": {theta0}}}),
                "spring": (kind: "torsion_spring", params: {{"k": {k}, "c": {c}}}),
                "ground": (kind: "constant", params: {{"value": 0.0, "quantity": "angle"}}),
                "still": (kind: "constant", params: {{"value": 0.0, "quantity": "angular_speed"}}),
                "neg": (kind: "gain", params: {{"k": -1.0, "quantity": "torque"}}),
                "none": (kind: "torque_source", params: {{"t": 0.0}}),
            }},
            wires: [(from: "shaft.theta", to: ["spring.theta1"]),
                    (from: "shaft.omega", to: ["spring.omega1"]),
                    (from: "ground.y", to: ["spring.theta2"]),
                    (from: "still.y", to: ["spring.omega2"]),
                    (from: "spring.t", to: ["neg.u"]), (from: "neg.y", to: ["shaft.t"]),
                    (from: "none.t", to: ["shaft.t_load"])],
            outports: [(name: "theta", from: "shaft.theta")],
        )"#
        );
        let model = Model::from_diagram(parse_diagram(&text, "spring.ron").unwrap());
        let mut compiled = model.compile(&crate::registry(), &Scope::new()).unwrap();
        let mut sim = model.diagram.simulation.clone();
        sim.rtol = 1e-10;
        sim.atol = 1e-12;
        let times: Vec<f64> = (0..=30).map(|i| i as f64 * 0.01).collect();
        let spec = RunSpec {
            t_start: 0.0,
            t_end: 0.3,
            output_times: Some(times),
            ..RunSpec::default()
        };
        let mut inputs = Inputs::none(&compiled);
        let tr = simulate(&mut compiled, &sim, &mut inputs, &spec, &mut |_| true).unwrap();
        let sigma = c / (2.0 * j);
        let wd = (k / j - sigma * sigma).sqrt();
        for (t, theta) in tr.time.iter().zip(tr.channel("theta").unwrap()) {
            let want = theta0 * (-sigma * t).exp() * ((wd * t).cos() + sigma / wd * (wd * t).sin());
            assert!((theta - want).abs() < 1e-6, "t {t}: {theta} vs {want}");
        }
    }

    #[test]
    fn inertia_stops_at_its_limit() {
        let p = [("j", 0.1.into()), ("theta_max", 0.5.into())];
        let mut h = Harness::new(tk_build(&INERTIA, &p).unwrap());
        h.run(2.0, 1e-4, &|_| vec![1.0, 0.0]);
        let y = h.outputs(&[1.0, 0.0]);
        assert!((y[0] - 0.5).abs() < 1e-6 && y[1].abs() < 1e-6, "{y:?}");
        assert!(tk_build(
            &INERTIA,
            &[("theta_max", 0.5.into()), ("theta0", 1.0.into())]
        )
        .is_err());
    }

    #[test]
    fn gear_converts_speed_and_torque() {
        let h = Harness::new(tk_build(&GEAR, &[("ratio", 4.0.into())]).unwrap());
        assert_eq!(h.outputs(&[100.0, 20.0]), vec![25.0, 5.0]);
        let lossy = [("ratio", 4.0.into()), ("eta", 0.8.into())];
        let h = Harness::new(tk_build(&GEAR, &lossy).unwrap());
        // Driving: the input shaft supplies the output's power and the losses.
        let y = h.outputs(&[100.0, 20.0]);
        assert!((y[1] * 100.0 * 0.8 - 20.0 * 25.0).abs() < 1e-9);
        // Driven back: the input shaft gets less than the output gives.
        let y = h.outputs(&[100.0, -20.0]);
        assert!((y[1] + 20.0 * 0.8 / 4.0).abs() < 1e-12);
        assert!(tk_build(&GEAR, &[("ratio", 0.0.into())]).is_err());
    }

    #[test]
    fn torque_source() {
        let h = Harness::new(tk_build(&TORQUE_SOURCE, &[("t", 2.5.into())]).unwrap());
        assert_eq!(h.outputs(&[]), vec![2.5]);
        let p = [("t", 2.5.into()), ("input", 1.0.into())];
        let h = Harness::new(tk_build(&TORQUE_SOURCE, &p).unwrap());
        assert_eq!(h.outputs(&[1.0]), vec![3.5]);
    }
}
