//! Fixed-displacement pump.

use servoscope_engine::{Block, BlockKind, BlockSpec, Built, Io, ParamResult, Params, Quantity};

/// Fixed-displacement pump with leakage and torque losses (Hussain thesis
/// fixed-displacement pump; docs/effects.md `pump_leakage`, Ivliev et al.; Hopsan
/// HydraulicFixedDisplacementPump):
///
/// `q = D omega - k_l (p_out - p_in)`
/// `torque = D (p_out - p_in) + b_v omega + (t_c + k_tp |p_out - p_in|) tanh(omega / w_eps)`
///
/// (`k_tp` is the pressure-dependent friction torque of the Simscape analytical pump,
/// Ivliev et al.: `T_0 + k_TP |dp|`.)
///
/// Ports: inputs `omega` [rad/s] (shaft speed), `p_in` (suction), `p_out` (delivery) [Pa],
/// all direct; outputs `q` [m^3/s] (delivered into the outlet, drawn from the inlet),
/// `torque` [N m] (shaft torque the drive must supply).
/// Parameters: `d` 1e-6 m^3/rad (displacement per radian; Hopsan's D_p per rev is
/// `2 pi d`), `k_l` 0 m^3/(s Pa), `b_v` 0 N m s/rad (viscous), `t_c` 0 N m (Coulomb),
/// `k_tp` 0 N m/Pa (friction torque per unit pressure difference), `w_eps` 1 rad/s
/// (Coulomb regularisation).
pub struct Pump {
    d: f64,
    k_l: f64,
    b_v: f64,
    t_c: f64,
    k_tp: f64,
    w_eps: f64,
}

impl Block for Pump {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let (w, p_in, p_out) = (io.u[0], io.u[1], io.u[2]);
        let dp = p_out - p_in;
        y[0] = self.d * w - self.k_l * dp;
        y[1] = self.d * dp
            + self.b_v * w
            + (self.t_c + self.k_tp * dp.abs()) * (w / self.w_eps).tanh();
    }
}

fn build(p: &Params) -> ParamResult<Built> {
    let d = p.positive("d", 1e-6)?;
    let k_l = p.non_negative("k_l", 0.0)?;
    let b_v = p.non_negative("b_v", 0.0)?;
    let t_c = p.non_negative("t_c", 0.0)?;
    let k_tp = p.non_negative("k_tp", 0.0)?;
    let w_eps = p.positive("w_eps", 1.0)?;
    let spec = BlockSpec::new()
        .input("omega", Quantity::AngularSpeed)
        .input("p_in", Quantity::Pressure)
        .input("p_out", Quantity::Pressure)
        .output("q", Quantity::Flow)
        .output("torque", Quantity::Torque);
    Ok(Built::new(
        spec,
        Pump {
            d,
            k_l,
            b_v,
            t_c,
            k_tp,
            w_eps,
        },
    ))
}

pub const PUMP: BlockKind = BlockKind {
    name: "pump",
    category: "hydraulic",
    summary:
        "Fixed-displacement pump: q = D omega - k_l dp, torque with viscous and Coulomb losses",
    build,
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
}
