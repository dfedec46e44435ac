//! Motors.

use servoscope_engine::{Block, BlockSpec, Built, Io, ParamError, ParamResult, Params, Quantity};

/// Permanent-magnet brushed DC motor (Ivliev et al., stock Simscape DC motor; also the
/// equivalent-DC model of a BLDC, Hussain §2.10):
///
/// ```text
/// L di/dt = v - R i - ke omega
/// J domega/dt = kt i - b omega - t_load
/// torque = kt i   (electromagnetic torque)
/// ```
///
/// No-load steady speed `omega = kt v / (kt ke + R b)`. States `i`, `omega`.
///
/// A drive with a current limit `i_max` cuts the voltage back by a current loop of time
/// constant `tau_i` once |i| nears the limit (a chopper's limit, averaged):
///
/// ```text
/// v_max = ke omega + R i_max + (L / tau_i) (i_max - i)
/// v_min = ke omega - R i_max - (L / tau_i) (i_max + i)
/// L di/dt = clamp(v, v_min, v_max) - R i - ke omega
/// ```
///
/// Below the limit the clamp does not act; at it, di/dt = 0.
pub struct DcMotor {
    r: f64,
    l: f64,
    ke: f64,
    kt: f64,
    j: f64,
    b: f64,
    omega0: f64,
    limit: Option<CurrentLimit>,
}

/// A drive's current limit: the largest |i| (A) and its loop's time constant (s).
struct CurrentLimit {
    i_max: f64,
    tau_i: f64,
}

impl DcMotor {
    /// The voltage the drive applies for a command `v` at current `i` and speed `w`.
    fn applied(&self, v: f64, i: f64, w: f64) -> f64 {
        match &self.limit {
            None => v,
            Some(CurrentLimit { i_max, tau_i }) => {
                let (emf, k) = (self.ke * w, self.l / tau_i);
                let v_max = emf + self.r * i_max + k * (i_max - i);
                let v_min = emf - self.r * i_max - k * (i_max + i);
                v.clamp(v_min, v_max)
            }
        }
    }
}

impl Block for DcMotor {
    fn init(&self, x: &mut [f64], _d: &mut [f64]) {
        x[1] = self.omega0;
    }
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        y[0] = io.x[1];
        y[1] = io.x[0];
        y[2] = self.kt * io.x[0];
    }
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let (i, w) = (io.x[0], io.x[1]);
        let v = self.applied(io.u[0], i, w);
        dx[0] = (v - self.r * i - self.ke * w) / self.l;
        dx[1] = (self.kt * i - self.b * w - io.u[1]) / self.j;
    }
}

pub fn build_dc_motor(p: &Params) -> ParamResult<Built> {
    let r = p.positive("r", 0.32, "Ohm", "armature resistance")?;
    let l = p.positive("l", 2e-3, "H", "armature inductance")?;
    let ke = p.positive("ke", 0.0859, "V s/rad", "back-EMF constant")?;
    let kt = p.positive("kt", 0.0859, "N m/A", "torque constant")?;
    let j = p.positive("j", 1e-4, "kg m^2", "rotor inertia")?;
    let b = p.non_negative("b", 1e-5, "N m s/rad", "viscous friction")?;
    let omega0 = p.number("omega0", 0.0, "rad/s", "initial speed")?;
    let i_max = p.positive(
        "i_max",
        f64::MAX,
        "A",
        "drive current limit (none by default)",
    )?;
    let tau_i = p.positive(
        "tau_i",
        2e-4,
        "s",
        "time constant of the current-limit loop",
    )?;
    if i_max == f64::MAX && p.has("tau_i") {
        return Err(ParamError::new(
            "tau_i",
            "sets the current limit's loop, and there is no limit without i_max",
        ));
    }
    let limit = (i_max < f64::MAX).then_some(CurrentLimit { i_max, tau_i });
    Ok(Built::new(
        BlockSpec::new()
            .input_lagged("v", Quantity::Voltage, "armature voltage")
            .input_lagged("t_load", Quantity::Torque, "load torque")
            .output("omega", Quantity::AngularSpeed, "rotor speed")
            .output("i", Quantity::Current, "armature current")
            .output("torque", Quantity::Torque, "electromagnetic torque kt i")
            .state("i", Quantity::Current)
            .state("omega", Quantity::AngularSpeed),
        DcMotor {
            r,
            l,
            ke,
            kt,
            j,
            b,
            omega0,
            limit,
        },
    ))
}

/// Linear force motor of a direct-drive valve: a coil (R, L) driven by a voltage, with
/// optional back-EMF from the armature velocity:
///
/// ```text
/// L di/dt = v - R i - ke v_arm
/// force   = kf i
/// ```
///
/// The input `v_arm` exists only with `ke > 0`. State `i`.
pub struct ForceMotor {
    r: f64,
    l: f64,
    kf: f64,
    ke: f64,
}

impl Block for ForceMotor {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let i = io.x[0];
        y[0] = self.kf * i;
        y[1] = i;
    }
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let (v, i) = (io.u[0], io.x[0]);
        let emf = if self.ke > 0.0 {
            let v_arm = io.u[1];
            self.ke * v_arm
        } else {
            0.0
        };
        dx[0] = (v - self.r * i - emf) / self.l;
    }
}

pub fn build_force_motor(p: &Params) -> ParamResult<Built> {
    let r = p.positive("r", 5.0, "Ohm", "coil resistance")?;
    let l = p.positive("l", 5e-3, "H", "coil inductance")?;
    let kf = p.number("kf", 20.0, "N/A", "force constant")?;
    let ke = p.non_negative("ke", 0.0, "V s/m", "back-EMF constant (0 = none)")?;
    let mut spec = BlockSpec::new().input_lagged("v", Quantity::Voltage, "coil voltage");
    if ke > 0.0 {
        spec = spec.input_lagged("v_arm", Quantity::Velocity, "armature velocity");
    }
    Ok(Built::new(
        spec.output("force", Quantity::Force, "force kf i")
            .output("i", Quantity::Current, "coil current")
            .state("i", Quantity::Current),
        ForceMotor { r, l, kf, ke },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{self, Harness};
    use servoscope_engine::{BlockKind, ParamValue};

    #[test]
    fn dc_motor_reaches_the_no_load_steady_speed() {
        let kind = BlockKind {
            name: "dc_motor",
            category: "electrical",
            summary: "",
            build: build_dc_motor,
        };
        let (r, kt, ke, b) = (0.32, 0.0859, 0.0859, 1e-5);
        let built = testkit::build(&kind, &[("b", ParamValue::Number(b))]).unwrap();
        assert!(built.spec.inputs.iter().all(|p| !p.direct));
        let mut h = Harness::new(built);
        // poles -80 +- 177j rad/s: after 0.4 s the transient is e^-32 of its start
        let out = h.run(0.4, 1e-5, &|_| vec![24.0, 0.0]);
        let y = &out.last().unwrap().1;
        let w = kt * 24.0 / (kt * ke + r * b);
        assert!((y[0] - w).abs() < 1e-6 * w, "{} vs {w}", y[0]);
        // the current then only covers the viscous torque
        assert!(
            (y[1] - b * w / kt).abs() < 1e-6,
            "i {} vs {}",
            y[1],
            b * w / kt
        );
        assert!((y[2] - b * w).abs() < 1e-7);
        // a load torque lowers the speed by R T / (kt ke + R b)
        let out = h.run(0.8, 1e-5, &|_| vec![24.0, 0.05]);
        let w2 = (kt * 24.0 - r * 0.05) / (kt * ke + r * b);
        assert!((out.last().unwrap().1[0] - w2).abs() < 1e-5 * w2);
    }

    #[test]
    fn a_current_limit_holds_the_stalled_motor_at_its_limit() {
        let kind = BlockKind {
            name: "dc_motor",
            category: "electrical",
            summary: "",
            build: build_dc_motor,
        };
        // 24 V on a held rotor would drive 75 A through 0.32 Ohm; the drive allows 20 A.
        let (r, l, i_max, tau_i) = (0.32, 2e-3, 20.0, 2e-4);
        let limited = [
            ("i_max", ParamValue::Number(i_max)),
            ("tau_i", ParamValue::Number(tau_i)),
            ("j", ParamValue::Number(1e3)),
        ];
        let mut h = Harness::new(testkit::build(&kind, &limited).unwrap());
        let out = h.run(0.05, 1e-6, &|_| vec![24.0, 0.0]);
        // Full voltage until the loop takes over near the limit: L di/dt = 24 V at first.
        let (t1, y1) = out.iter().find(|(t, _)| *t >= 1e-4).unwrap();
        assert!(
            (y1[1] - 24.0 / l * t1).abs() < 0.02 * y1[1],
            "i {} at {t1}",
            y1[1]
        );
        // Then the current settles at the limit within a few tau_i of reaching it, and
        // stays (the rotor's speed stays near zero, so the back-EMF is negligible).
        let settled = out.iter().filter(|(t, _)| *t > 0.01);
        for (t, y) in settled {
            assert!((y[1] - i_max).abs() < 1e-3 * i_max, "i {} at {t}", y[1]);
        }
        // and in reverse
        let out = h.run(0.1, 1e-6, &|_| vec![-24.0, 0.0]);
        let i_end = out.last().unwrap().1[1];
        assert!((i_end + i_max).abs() < 1e-3 * i_max, "i {i_end}");
        // Below the limit the drive does not act: a 5 V stall draws 5/R.
        let out = h.run(0.2, 1e-6, &|_| vec![5.0, 0.0]);
        let i_end = out.last().unwrap().1[1];
        assert!((i_end - 5.0 / r).abs() < 1e-3 * 5.0 / r, "i {i_end}");
        // A loop time constant without a limit would be ignored: refused.
        let err = testkit::build(&kind, &[("tau_i", ParamValue::Number(tau_i))])
            .err()
            .expect("tau_i without i_max is refused");
        assert!(err.to_string().contains("no limit without i_max"), "{err}");
    }

    #[test]
    fn force_motor_current_and_force() {
        let kind = BlockKind {
            name: "force_motor",
            category: "electrical",
            summary: "",
            build: build_force_motor,
        };
        let mut h = Harness::new(testkit::build(&kind, &[]).unwrap());
        let tau = 5e-3 / 5.0;
        for (t, y) in h.run(5e-3, 1e-6, &|_| vec![10.0]) {
            let i = 2.0 * (1.0 - (-t / tau).exp());
            assert!((y[1] - i).abs() < 1e-9);
            assert!((y[0] - 20.0 * i).abs() < 1e-8);
        }
    }
}
