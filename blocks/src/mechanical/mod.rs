//! # Mechanical (translational) blocks
//!
//! The load side of an actuator: masses with friction, compliance, backlash and end
//! stops, and standalone springs, dampers, friction maps and backlash links. All SI:
//! positions m, velocities m/s, forces N. Friction forces are returned with the sign
//! of the velocity (they oppose motion when subtracted).

use servoscope_engine::{ParamError, ParamResult, Params, Registry};

pub mod backlash;
pub mod friction;
pub mod mass;
pub mod rotational;
pub mod spring;

/// Stribeck static friction curve (docs/effects.md `stribeck_friction`):
///
/// `g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2)`, `F_f = g(v) tanh(v / v_eps)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stribeck {
    pub fc: f64,
    pub fs: f64,
    pub vs: f64,
    pub v_eps: f64,
}

impl Stribeck {
    /// The Stribeck curve `g(v)` (N).
    #[inline]
    pub fn g(&self, v: f64) -> f64 {
        let r = v / self.vs;
        self.fc + (self.fs - self.fc) * (-r * r).exp()
    }
    /// Regularised static friction force (N), sign of `v`.
    #[inline]
    pub fn force(&self, v: f64) -> f64 {
        self.g(v) * (v / self.v_eps).tanh()
    }
}

/// LuGre friction (docs/effects.md `lugre_friction`; Hussain thesis eqs. 3.3-3.5):
///
/// `dz/dt = v - sigma0 |v| z / g(v)`, `F_f = sigma0 z + sigma1 dz/dt`
/// with `g` the Stribeck curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LuGre {
    pub curve: Stribeck,
    pub sigma0: f64,
    pub sigma1: f64,
}

impl LuGre {
    /// `(F_f, dz/dt)` at velocity `v` and bristle deflection `z`.
    #[inline]
    pub fn eval(&self, v: f64, z: f64) -> (f64, f64) {
        let dz = v - self.sigma0 * v.abs() * z / self.curve.g(v);
        (self.sigma0 * z + self.sigma1 * dz, dz)
    }
}

/// Reads `fc`, `fs`, `vs`, `v_eps`.
pub(crate) fn read_stribeck(p: &Params) -> ParamResult<Stribeck> {
    let fc = p.non_negative("fc", 100.0, "N", "Coulomb friction force")?;
    let fs = p.non_negative("fs", 150.0, "N", "static (breakaway) friction force")?;
    let vs = p.positive("vs", 5e-3, "m/s", "Stribeck velocity")?;
    let v_eps = p.positive("v_eps", 1e-5, "m/s", "regularisation velocity of the sign")?;
    Ok(Stribeck { fc, fs, vs, v_eps })
}

/// Reads `sigma0`, `sigma1` (default `sqrt(sigma0 m)`) on top of a Stribeck curve;
/// `check` rejects a curve that reaches zero (LuGre divides by `g(v)`).
pub(crate) fn read_lugre(p: &Params, curve: Stribeck, m: f64, check: bool) -> ParamResult<LuGre> {
    let sigma0 = p.positive("sigma0", 1e6, "N/m", "LuGre bristle stiffness")?;
    let sigma1 = p.non_negative(
        "sigma1",
        (sigma0 * m).sqrt(),
        "N s/m",
        "LuGre bristle damping (default: sqrt(sigma0 m))",
    )?;
    if check && curve.fc.min(curve.fs) <= 0.0 {
        return Err(ParamError::new(
            if curve.fc <= 0.0 { "fc" } else { "fs" },
            "LuGre friction needs fc > 0 and fs > 0 (it divides by the Stribeck curve)",
        ));
    }
    Ok(LuGre {
        curve,
        sigma0,
        sigma1,
    })
}

/// Adds every mechanical block kind to the registry.
pub fn register(r: &mut Registry) {
    r.add(mass::MASS);
    r.add(spring::SPRING);
    r.add(spring::DAMPER);
    r.add(friction::FRICTION);
    r.add(friction::LUGRE_FRICTION);
    r.add(backlash::BACKLASH_LINK);
    r.add(rotational::INERTIA);
    r.add(rotational::TORSION_SPRING);
    r.add(rotational::GEAR);
    r.add(rotational::TORQUE_SOURCE);
}
