//! # Hydraulic blocks
//!
//! Signal-flow (causal) hydraulic blocks in the Hussain/Simulink convention:
//! resistive blocks (orifices, valves, pumps) take pressures in and give flows out;
//! capacitive blocks (volumes, cylinder chambers, accumulators) take flows in and give
//! pressures out. All quantities SI, pressures gauge (Pa), flows m^3/s.
//!
//! The orifice law is implemented once, in [`orifice::OrificeLaw`], and shared by every
//! block with a metering edge (orifice, valves, check and relief valves).

use servoscope_engine::Registry;

pub mod accumulator;
pub mod cylinder;
pub mod line;
pub mod onoff;
pub mod orifice;
pub mod pump;
pub mod relief;
pub mod source;
pub mod spool;
pub mod valve;
pub mod volume;

/// Atmospheric pressure used by the air-entrainment law and the accumulator (Pa).
pub const P_ATM: f64 = 101_325.0;

/// Polytropic exponent of the entrained air (docs/effects.md `air_entrainment`).
const AIR_N: f64 = 1.4;

/// Effective bulk modulus of oil with entrained free air (docs/effects.md `air_entrainment`):
///
/// `beta_eff(p) = beta / (1 + eps (p_atm/(p + p_atm))^(1/1.4) beta / (1.4 (p + p_atm)))`
///
/// `p` is gauge pressure. With `eps = 0` this returns `beta` exactly. The absolute
/// pressure is floored at 1 kPa so that the law stays finite in deep (non-physical)
/// vacuum.
#[inline]
pub fn beta_eff(beta: f64, eps: f64, p: f64) -> f64 {
    if eps <= 0.0 {
        return beta;
    }
    let pabs = (p + P_ATM).max(1e3);
    let air = eps * (P_ATM / pabs).powf(1.0 / AIR_N) * beta / (AIR_N * pabs);
    beta / (1.0 + air)
}

/// Adds every hydraulic block kind to the registry.
pub fn register(r: &mut Registry) {
    r.add(source::PRESSURE_SOURCE);
    r.add(source::TANK);
    r.add(orifice::ORIFICE);
    r.add(valve::FOUR_WAY_VALVE);
    r.add(spool::DDV_SPOOL);
    r.add(cylinder::CYLINDER);
    r.add(volume::VOLUME);
    r.add(relief::CHECK_VALVE);
    r.add(relief::RELIEF_VALVE);
    r.add(pump::PUMP);
    r.add(pump::VARIABLE_PUMP);
    r.add(pump::HYDRAULIC_MOTOR);
    r.add(pump::VARIABLE_MOTOR);
    r.add(accumulator::ACCUMULATOR);
    r.add(line::LINE);
    r.add(onoff::ONOFF_VALVE);
    r.add(valve::DIRECTIONAL_VALVE_43);
    r.add(valve::SERVO_VALVE_43);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every hydraulic and mechanical kind builds with no parameters and evaluates to
    /// finite numbers at rest and at a busy operating point.
    #[test]
    fn every_kind_builds_with_defaults_and_evaluates() {
        use servoscope_engine::Io;
        let r = crate::registry();
        let mut n = 0;
        for kind in r
            .kinds()
            .filter(|k| k.category == "hydraulic" || k.category == "mechanical")
        {
            n += 1;
            let b =
                crate::testkit::build(kind, &[]).unwrap_or_else(|e| panic!("{}: {e}", kind.name));
            let spec = &b.spec;
            let mut x = vec![0.0; spec.states.len()];
            let mut d = vec![0.0; spec.discrete_states];
            b.block.init(&mut x, &mut d);
            for level in [0.0, 1.0, -1.0] {
                let u: Vec<f64> = spec
                    .inputs
                    .iter()
                    .map(|p| level * p.quantity.typical_scale() * 0.7)
                    .collect();
                let xs: Vec<f64> = spec
                    .states
                    .iter()
                    .zip(&x)
                    .map(|(s, x0)| x0 + level * s.quantity.typical_scale() * 0.3)
                    .collect();
                let io = Io {
                    t: 0.1,
                    u: &u,
                    x: &xs,
                    d: &d,
                };
                let mut y = vec![f64::NAN; spec.outputs.len()];
                b.block.outputs(&io, &mut y);
                let mut dx = vec![f64::NAN; xs.len()];
                b.block.derivatives(&io, &mut dx);
                let mut g = vec![f64::NAN; spec.zero_crossings];
                b.block.zero_crossings(&io, &mut g);
                for v in y.iter().chain(&dx).chain(&g) {
                    assert!(
                        v.is_finite(),
                        "{} at level {level}: {y:?} {dx:?} {g:?}",
                        kind.name
                    );
                }
            }
        }
        assert_eq!(n, 28);
        for name in [
            "pressure_source",
            "tank",
            "orifice",
            "four_way_valve",
            "ddv_spool",
            "cylinder",
            "volume",
            "mass",
        ] {
            assert!(r.get(name).is_some(), "{name}");
        }
    }

    #[test]
    fn beta_eff_without_air_is_beta() {
        assert_eq!(beta_eff(1.2e9, 0.0, 3e6), 1.2e9);
    }

    #[test]
    fn beta_eff_with_air_at_atmosphere() {
        // At p = 0 gauge: beta / (1 + eps beta / (1.4 p_atm)).
        let b = beta_eff(1.2e9, 0.01, 0.0);
        let want = 1.2e9 / (1.0 + 0.01 * 1.2e9 / (1.4 * P_ATM));
        assert!((b - want).abs() < 1e-6 * want);
        // Stiffer at high pressure, always below beta.
        let hi = beta_eff(1.2e9, 0.01, 2e7);
        assert!(hi > b && hi < 1.2e9);
    }
}
