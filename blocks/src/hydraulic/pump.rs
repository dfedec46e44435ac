//! Displacement machines: fixed and variable pumps and motors.

use servoscope_engine::{
    Block, BlockKind, BlockSpec, Built, Io, ParamError, ParamResult, Params, Quantity,
};

/// The losses and displacement shared by pumps and motors (Hussain thesis; docs/effects.md
/// `pump_leakage`, Ivliev et al.; Hopsan HydraulicFixedDisplacementPump,
/// HydraulicVariableDisplacementPump, HydraulicMotorQ):
///
/// with `D = d eps` (`eps = 1` for a fixed machine) and `dp` the pressure rise across it,
/// - leakage `k_l dp (1 + |dp| / p_l)` from the high to the low port: the gaps open
///   under pressure, and `p_l` is where the leakage coefficient has doubled (none by
///   default),
/// - friction torque `b_v omega + (t_c + k_tp |dp|) tanh(omega / w_eps)` (`k_tp` is the
///   pressure-dependent friction of the Simscape analytical pump, Ivliev et al.: `T_0 + k_TP
///   |dp|`).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Machine {
    d: f64,
    k_l: f64,
    p_l: f64,
    b_v: f64,
    t_c: f64,
    k_tp: f64,
    w_eps: f64,
}

impl Machine {
    /// Leakage flow from the high to the low port at a pressure difference `dp`.
    #[inline]
    fn leakage(&self, dp: f64) -> f64 {
        self.k_l * dp * (1.0 + dp.abs() / self.p_l)
    }

    #[inline]
    fn friction(&self, omega: f64, dp: f64) -> f64 {
        self.b_v * omega + (self.t_c + self.k_tp * dp.abs()) * (omega / self.w_eps).tanh()
    }
}

fn read_machine(p: &Params) -> ParamResult<Machine> {
    let m = read_machine_values(p)?;
    if m.k_l == 0.0 && p.has("p_l") {
        return Err(ParamError::new(
            "p_l",
            "grows the leakage k_l with pressure, and k_l is 0",
        ));
    }
    Ok(m)
}

fn read_machine_values(p: &Params) -> ParamResult<Machine> {
    Ok(Machine {
        d: p.positive(
            "d",
            1e-6,
            "m^3/rad",
            "displacement per radian (Hopsan's D per revolution is 2 pi d)",
        )?,
        k_l: p.non_negative("k_l", 0.0, "m^3/(s Pa)", "leakage across the machine")?,
        p_l: p.positive(
            "p_l",
            f64::MAX,
            "Pa",
            "pressure difference at which the leakage coefficient doubles (none by default)",
        )?,
        b_v: p.non_negative("b_v", 0.0, "N m s/rad", "viscous friction torque")?,
        t_c: p.non_negative("t_c", 0.0, "N m", "Coulomb friction torque")?,
        k_tp: p.non_negative(
            "k_tp",
            0.0,
            "N m/Pa",
            "friction torque per unit pressure difference",
        )?,
        w_eps: p.positive(
            "w_eps",
            1.0,
            "rad/s",
            "regularisation speed of the Coulomb torque",
        )?,
    })
}

/// Pump driven at the shaft speed `omega`:
///
/// `q = D omega - k_l (p_out - p_in)`
/// `torque = D (p_out - p_in) + b_v omega + (t_c + k_tp |p_out - p_in|) tanh(omega / w_eps)`
///
/// with `D = d` (fixed) or `D = d eps` (variable: the setting `eps`, the fraction of the
/// full displacement, is an input; negative `eps` reverses the flow). The block does not
/// hold `eps` to -1..1 (as Hopsan's pump): the machine's stops are a saturation upstream.
/// `q` is delivered into the outlet and drawn from the inlet; `torque` is what the drive
/// must supply.
pub struct Pump {
    m: Machine,
    variable: bool,
}

impl Block for Pump {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let (omega, p_in, p_out) = (io.u[0], io.u[1], io.u[2]);
        let eps = if self.variable { io.u[3] } else { 1.0 };
        let (d, dp) = (self.m.d * eps, p_out - p_in);
        y[0] = d * omega - self.m.leakage(dp);
        y[1] = d * dp + self.m.friction(omega, dp);
    }
}

fn pump_ports(spec: BlockSpec) -> BlockSpec {
    spec.input("omega", Quantity::AngularSpeed, "shaft speed")
        .input("p_in", Quantity::Pressure, "suction pressure")
        .input("p_out", Quantity::Pressure, "delivery pressure")
}

fn build_pump(p: &Params) -> ParamResult<Built> {
    let m = read_machine(p)?;
    let spec = pump_ports(BlockSpec::new())
        .output("q", Quantity::Flow, "flow delivered into the outlet")
        .output("torque", Quantity::Torque, "torque the drive supplies");
    Ok(Built::new(spec, Pump { m, variable: false }))
}

fn build_variable_pump(p: &Params) -> ParamResult<Built> {
    let m = read_machine(p)?;
    let spec = pump_ports(BlockSpec::new())
        .input("eps", Quantity::Signal, "fraction of the full displacement")
        .output("q", Quantity::Flow, "flow delivered into the outlet")
        .output("torque", Quantity::Torque, "torque the drive supplies");
    Ok(Built::new(spec, Pump { m, variable: true }))
}

pub const PUMP: BlockKind = BlockKind {
    name: "pump",
    category: "hydraulic",
    summary:
        "Fixed-displacement pump: q = D omega - k_l dp, torque with viscous and Coulomb losses",
    build: build_pump,
};

pub const VARIABLE_PUMP: BlockKind = BlockKind {
    name: "variable_pump",
    category: "hydraulic",
    summary: "Variable-displacement pump: q = D eps omega - k_l dp, the setting eps an input",
    build: build_variable_pump,
};

/// Hydraulic motor between ports A and B, turning at the shaft speed `omega` (from an
/// inertia):
///
/// `q = D omega + k_l (p_a - p_b)` (drawn from A, returned to B)
/// `torque = D (p_a - p_b) - b_v omega - (t_c + k_tp |p_a - p_b|) tanh(omega / w_eps)`
///
/// with `D = d` (fixed) or `D = d eps` (variable, `eps` not limited, as for the pump).
/// The shaft's inertia is a separate `inertia` block; Hopsan's motor with `J_m` is this
/// motor driving one.
pub struct Motor {
    m: Machine,
    variable: bool,
}

impl Block for Motor {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let (omega, p_a, p_b) = (io.u[0], io.u[1], io.u[2]);
        let eps = if self.variable { io.u[3] } else { 1.0 };
        let (d, dp) = (self.m.d * eps, p_a - p_b);
        y[0] = d * omega + self.m.leakage(dp);
        y[1] = d * dp - self.m.friction(omega, dp);
    }
}

fn motor_ports(spec: BlockSpec) -> BlockSpec {
    spec.input("omega", Quantity::AngularSpeed, "shaft speed")
        .input(
            "p_a",
            Quantity::Pressure,
            "pressure at port A (inlet when turning forward)",
        )
        .input("p_b", Quantity::Pressure, "pressure at port B")
}

fn motor_outputs(spec: BlockSpec) -> BlockSpec {
    spec.output("q", Quantity::Flow, "flow drawn from A and returned to B")
        .output("torque", Quantity::Torque, "torque delivered at the shaft")
}

fn build_motor(p: &Params) -> ParamResult<Built> {
    let m = read_machine(p)?;
    let spec = motor_outputs(motor_ports(BlockSpec::new()));
    Ok(Built::new(spec, Motor { m, variable: false }))
}

fn build_variable_motor(p: &Params) -> ParamResult<Built> {
    let m = read_machine(p)?;
    let setting = "fraction of the full displacement";
    let spec = motor_outputs(motor_ports(BlockSpec::new()).input("eps", Quantity::Signal, setting));
    Ok(Built::new(spec, Motor { m, variable: true }))
}

pub const HYDRAULIC_MOTOR: BlockKind = BlockKind {
    name: "hydraulic_motor",
    category: "hydraulic",
    summary: "Fixed-displacement motor: q = D omega + k_l dp, torque D dp less friction",
    build: build_motor,
};

pub const VARIABLE_MOTOR: BlockKind = BlockKind {
    name: "variable_motor",
    category: "hydraulic",
    summary: "Variable-displacement motor: displacement D eps, the setting eps an input",
    build: build_variable_motor,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{build as tk_build, Harness};

    #[test]
    fn flow_and_torque() {
        let p = [
            ("d", 2e-6.into()),
            ("k_l", 1e-12.into()),
            ("b_v", 1e-3.into()),
            ("t_c", 0.5.into()),
        ];
        let h = Harness::new(tk_build(&PUMP, &p).unwrap());
        let y = h.outputs(&[300.0, 1e5, 1e7]);
        let dp = 1e7 - 1e5;
        assert!((y[0] - (2e-6 * 300.0 - 1e-12 * dp)).abs() < 1e-18);
        assert!((y[1] - (2e-6 * dp + 1e-3 * 300.0 + 0.5 * 300.0_f64.tanh())).abs() < 1e-12);
        // Ideal pump by default.
        let h = Harness::new(tk_build(&PUMP, &[]).unwrap());
        let y = h.outputs(&[100.0, 0.0, 5e6]);
        assert!(
            (y[0] - 1e-4).abs() < 1e-18 && (y[1] - 5.0).abs() < 1e-12,
            "{y:?}"
        );
    }

    #[test]
    fn leakage_grows_with_pressure_to_twice_at_p_l() {
        let p = [
            ("d", 2e-6.into()),
            ("k_l", 1e-12.into()),
            ("p_l", 2e7.into()),
        ];
        let h = Harness::new(tk_build(&PUMP, &p).unwrap());
        // At dp = p_l the loss is twice the constant coefficient's; at dp -> 0 it is it.
        let y = h.outputs(&[0.0, 0.0, 2e7]);
        assert!((y[0] + 2.0 * 1e-12 * 2e7).abs() < 1e-18, "{}", y[0]);
        let y = h.outputs(&[0.0, 0.0, 1e3]);
        assert!(
            (y[0] + 1e-12 * 1e3 * (1.0 + 1e3 / 2e7)).abs() < 1e-22,
            "{}",
            y[0]
        );
        // Reversed pressure, reversed leakage, same size.
        let y = h.outputs(&[0.0, 2e7, 0.0]);
        assert!((y[0] - 2.0 * 1e-12 * 2e7).abs() < 1e-18, "{}", y[0]);
        // Growth of a leakage that is not there would be ignored: refused.
        let err = tk_build(&PUMP, &[("p_l", 2e7.into())])
            .err()
            .expect("p_l without k_l is refused");
        assert!(err.to_string().contains("k_l is 0"), "{err}");
    }

    #[test]
    fn pressure_dependent_friction_torque() {
        // T_0 + k_TP |dp| of the Simscape analytical pump, signed by the shaft speed.
        let p = [
            ("d", 2e-6.into()),
            ("t_c", 0.05.into()),
            ("k_tp", 0.6e-6.into()),
        ];
        let h = Harness::new(tk_build(&PUMP, &p).unwrap());
        for (w, p_in, p_out) in [(200.0, 1e5, 4e6), (-150.0, 3e6, 2e5)] {
            let dp: f64 = p_out - p_in;
            let y = h.outputs(&[w, p_in, p_out]);
            let want = 2e-6 * dp + (0.05 + 0.6e-6 * dp.abs()) * (w / 1.0).tanh();
            assert!((y[1] - want).abs() < 1e-12, "{} vs {want}", y[1]);
        }
    }

    #[test]
    fn variable_pump_scales_the_displacement() {
        let p = [("d", 2e-6.into()), ("k_l", 1e-12.into())];
        let h = Harness::new(tk_build(&VARIABLE_PUMP, &p).unwrap());
        let dp = 1e7 - 1e5;
        for eps in [0.397108, -0.5, 0.0] {
            let y = h.outputs(&[150.0, 1e5, 1e7, eps]);
            assert!((y[0] - (2e-6 * eps * 150.0 - 1e-12 * dp)).abs() < 1e-18);
            assert!((y[1] - 2e-6 * eps * dp).abs() < 1e-12);
        }
        // No silent stop: a setting beyond 1 gives its flow (limit it upstream).
        let y = h.outputs(&[150.0, 1e5, 1e7, 1.5]);
        assert!((y[0] - (2e-6 * 1.5 * 150.0 - 1e-12 * dp)).abs() < 1e-18);
        // eps = 1 is the fixed pump.
        let fixed = Harness::new(tk_build(&PUMP, &p).unwrap());
        assert_eq!(
            fixed.outputs(&[150.0, 1e5, 1e7]),
            h.outputs(&[150.0, 1e5, 1e7, 1.0])
        );
    }

    #[test]
    fn motor_flow_and_torque() {
        // Hopsan's example motor: D_m = 5e-5 m^3/rev, C_im = 1e-11.
        let d = 5e-5 / (2.0 * std::f64::consts::PI);
        let p = [("d", d.into()), ("k_l", 1e-11.into()), ("b_v", 0.2.into())];
        let h = Harness::new(tk_build(&HYDRAULIC_MOTOR, &p).unwrap());
        let (w, pa, pb) = (80.0, 1.2e7, 1e5);
        let y = h.outputs(&[w, pa, pb]);
        assert!((y[0] - (d * w + 1e-11 * (pa - pb))).abs() < 1e-18);
        assert!((y[1] - (d * (pa - pb) - 0.2 * w)).abs() < 1e-9);
        // A pump feeding a motor of the same displacement, no losses: the motor turns at
        // the pump speed and gives back the pump's torque.
        let pump = Harness::new(tk_build(&PUMP, &[("d", d.into())]).unwrap());
        let motor = Harness::new(tk_build(&HYDRAULIC_MOTOR, &[("d", d.into())]).unwrap());
        let q = pump.outputs(&[100.0, 0.0, 1e7])[0];
        assert!((q / d - 100.0).abs() < 1e-12);
        let (qm, tm) = (
            motor.outputs(&[100.0, 1e7, 0.0]),
            pump.outputs(&[100.0, 0.0, 1e7]),
        );
        assert!((qm[0] - q).abs() < 1e-18 && (qm[1] - tm[1]).abs() < 1e-9);
        // The variable motor at eps = -0.5 turns backwards at half displacement.
        let v = Harness::new(tk_build(&VARIABLE_MOTOR, &[("d", d.into())]).unwrap());
        let y = v.outputs(&[w, pa, pb, -0.5]);
        assert!((y[0] + 0.5 * d * w).abs() < 1e-18 && (y[1] + 0.5 * d * (pa - pb)).abs() < 1e-9);
    }
}
