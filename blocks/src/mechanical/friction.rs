//! Standalone friction maps: static Stribeck and dynamic LuGre.

use super::{read_lugre, read_stribeck, LuGre, Stribeck};
use servoscope_engine::{Block, BlockKind, BlockSpec, Built, Io, ParamResult, Params, Quantity};

/// Static Stribeck friction map (docs/effects.md `stribeck_friction`):
///
/// `F_f = (Fc + (Fs - Fc) exp(-(v/vs)^2)) tanh(v / v_eps) + b v`
///
/// The force has the sign of `v`: subtract it from the driving force.
pub struct Friction {
    curve: Stribeck,
    b: f64,
}

impl Block for Friction {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let v = io.u[0];
        y[0] = self.curve.force(v) + self.b * v;
    }
}

fn build_friction(p: &Params) -> ParamResult<Built> {
    let curve = read_stribeck(p)?;
    let b = p.non_negative("b", 0.0, "N s/m", "viscous friction coefficient")?;
    let spec = BlockSpec::new()
        .input("v", Quantity::Velocity, "sliding velocity")
        .output("f", Quantity::Force, "friction force, sign of v");
    Ok(Built::new(spec, Friction { curve, b }))
}

pub const FRICTION: BlockKind = BlockKind {
    name: "friction",
    category: "mechanical",
    summary: "Static Stribeck friction map v -> force (Coulomb, static, viscous)",
    build: build_friction,
};

/// LuGre dynamic friction (docs/effects.md `lugre_friction`; Hussain eqs. 3.3-3.5):
///
/// `dz/dt = v - sigma0 |v| z / g(v)`, `g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2)`,
/// `F_f = sigma0 z + sigma1 dz/dt + b v` (state `z`: the bristle deflection; `v_eps` is
/// read with the Stribeck curve but unused by LuGre).
pub struct LuGreFriction {
    lugre: LuGre,
    b: f64,
}

impl Block for LuGreFriction {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let v = io.u[0];
        let z = io.x[0];
        y[0] = self.lugre.eval(v, z).0 + self.b * v;
    }
    fn derivatives(&self, io: &Io, dx: &mut [f64]) {
        let (v, z) = (io.u[0], io.x[0]);
        dx[0] = self.lugre.eval(v, z).1;
    }
}

fn build_lugre(p: &Params) -> ParamResult<Built> {
    let curve = read_stribeck(p)?;
    let m = p.positive(
        "m",
        20.0,
        "kg",
        "moving mass (only for the default of sigma1)",
    )?;
    let lugre = read_lugre(p, curve, m, true)?;
    let b = p.non_negative("b", 0.0, "N s/m", "viscous friction coefficient")?;
    let spec = BlockSpec::new()
        .input("v", Quantity::Velocity, "sliding velocity")
        .output("f", Quantity::Force, "friction force")
        .state("z", Quantity::Position);
    Ok(Built::new(spec, LuGreFriction { lugre, b }))
}

pub const LUGRE_FRICTION: BlockKind = BlockKind {
    name: "lugre_friction",
    category: "mechanical",
    summary: "LuGre dynamic friction v -> force with bristle state z",
    build: build_lugre,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{build as tk_build, Harness};

    #[test]
    fn stribeck_map_values() {
        let h = Harness::new(tk_build(&FRICTION, &[]).unwrap());
        let f = |v: f64| h.outputs(&[v])[0];
        assert_eq!(f(0.0), 0.0);
        // At v = vs: Fc + (Fs - Fc)/e.
        let want = 100.0 + 50.0 * (-1.0_f64).exp();
        assert!((f(5e-3) - want).abs() < 1e-9);
        assert!((f(-5e-3) + want).abs() < 1e-9);
        // Just above v_eps the static level Fs (times tanh).
        assert!((f(1e-4) - 150.0 * 10.0_f64.tanh() * 1.0).abs() < 0.1);
        // Fast: Coulomb.
        assert!((f(0.5) - 100.0).abs() < 1e-9);
        // Regularised: f(v_eps) = g tanh(1).
        assert!(
            (f(1e-5) - (100.0 + 50.0 * (-(1e-5 / 5e-3_f64).powi(2)).exp()) * 1.0_f64.tanh()).abs()
                < 1e-9
        );
        let h = Harness::new(tk_build(&FRICTION, &[("b", 10.0.into())]).unwrap());
        assert!((h.outputs(&[0.5])[0] - 105.0).abs() < 1e-9);
    }

    #[test]
    fn lugre_steady_state_is_stribeck() {
        // Constant sliding velocity: z -> g(v)/sigma0 sign(v), F -> g(v).
        let mut h = Harness::new(tk_build(&LUGRE_FRICTION, &[]).unwrap());
        let v = 4e-3;
        // Bristle time constant g/(sigma0 v) = 32 ms: run 16 of them.
        h.run(0.5, 1e-5, &move |_| vec![v]);
        let f = h.outputs(&[v])[0];
        let g = 100.0 + 50.0 * (-(v / 5e-3_f64).powi(2)).exp();
        assert!((f - g).abs() < 1e-6 * g, "{f} vs {g}");
        assert!(tk_build(&LUGRE_FRICTION, &[("fc", 0.0.into())]).is_err());
    }
}
