//! Physical quantities carried by ports, and the units accepted at the edges
//! (RON parameters, CSV headers). Inside the engine everything is SI.

use serde::{Deserialize, Serialize};
use std::fmt;

/// The physical quantity a port, signal or state carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Dimensionless signal (commands, ratios, normalised values).
    Signal,
    Pressure,
    Flow,
    Position,
    Velocity,
    Acceleration,
    Force,
    Mass,
    Angle,
    AngularSpeed,
    Torque,
    Voltage,
    Current,
    Volume,
    Time,
    Frequency,
}

impl Quantity {
    pub const ALL: [Quantity; 16] = [
        Quantity::Signal,
        Quantity::Pressure,
        Quantity::Flow,
        Quantity::Position,
        Quantity::Velocity,
        Quantity::Acceleration,
        Quantity::Force,
        Quantity::Mass,
        Quantity::Angle,
        Quantity::AngularSpeed,
        Quantity::Torque,
        Quantity::Voltage,
        Quantity::Current,
        Quantity::Volume,
        Quantity::Time,
        Quantity::Frequency,
    ];

    /// SI unit symbol.
    pub fn si_unit(self) -> &'static str {
        match self {
            Quantity::Signal => "1",
            Quantity::Pressure => "Pa",
            Quantity::Flow => "m^3/s",
            Quantity::Position => "m",
            Quantity::Velocity => "m/s",
            Quantity::Acceleration => "m/s^2",
            Quantity::Force => "N",
            Quantity::Mass => "kg",
            Quantity::Angle => "rad",
            Quantity::AngularSpeed => "rad/s",
            Quantity::Torque => "N m",
            Quantity::Voltage => "V",
            Quantity::Current => "A",
            Quantity::Volume => "m^3",
            Quantity::Time => "s",
            Quantity::Frequency => "Hz",
        }
    }

    /// Typical magnitude in a fluid-power actuator, used to scale Newton unknowns
    /// and solver tolerances (design: 1e7 Pa, 1e-4 m^3/s, 1e-3 m).
    pub fn typical_scale(self) -> f64 {
        match self {
            Quantity::Signal => 1.0,
            Quantity::Pressure => 1e7,
            Quantity::Flow => 1e-4,
            Quantity::Position => 1e-3,
            Quantity::Velocity => 1e-2,
            Quantity::Acceleration => 1.0,
            Quantity::Force => 1e3,
            Quantity::Mass => 10.0,
            Quantity::Angle => 1.0,
            Quantity::AngularSpeed => 100.0,
            Quantity::Torque => 1.0,
            Quantity::Voltage => 1.0,
            Quantity::Current => 1.0,
            Quantity::Volume => 1e-4,
            Quantity::Time => 1.0,
            Quantity::Frequency => 10.0,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Quantity::Signal => "signal",
            Quantity::Pressure => "pressure",
            Quantity::Flow => "flow",
            Quantity::Position => "position",
            Quantity::Velocity => "velocity",
            Quantity::Acceleration => "acceleration",
            Quantity::Force => "force",
            Quantity::Mass => "mass",
            Quantity::Angle => "angle",
            Quantity::AngularSpeed => "angular_speed",
            Quantity::Torque => "torque",
            Quantity::Voltage => "voltage",
            Quantity::Current => "current",
            Quantity::Volume => "volume",
            Quantity::Time => "time",
            Quantity::Frequency => "frequency",
        }
    }

    /// The quantity of this one's time derivative, where the library has one (the rate
    /// of a position is a velocity, of an angle an angular speed, of a volume a flow).
    pub fn rate(self) -> Option<Quantity> {
        match self {
            Quantity::Position => Some(Quantity::Velocity),
            Quantity::Velocity => Some(Quantity::Acceleration),
            Quantity::Angle => Some(Quantity::AngularSpeed),
            Quantity::Volume => Some(Quantity::Flow),
            _ => None,
        }
    }

    pub fn from_name(name: &str) -> Option<Quantity> {
        Quantity::ALL.into_iter().find(|q| q.name() == name)
    }
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} [{}]", self.name(), self.si_unit())
    }
}

/// A unit known at the edges: its quantity and the factor that converts a value
/// in this unit to SI (`si = value * factor + offset`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unit {
    pub symbol: &'static str,
    pub quantity: Quantity,
    pub factor: f64,
}

const PSI: f64 = 6894.757293168361;
const RPM: f64 = std::f64::consts::PI / 30.0;

/// Every unit accepted in CSV headers, `--map` and RON parameter strings.
pub const UNITS: &[Unit] = &[
    Unit {
        symbol: "1",
        quantity: Quantity::Signal,
        factor: 1.0,
    },
    Unit {
        symbol: "-",
        quantity: Quantity::Signal,
        factor: 1.0,
    },
    Unit {
        symbol: "%",
        quantity: Quantity::Signal,
        factor: 0.01,
    },
    Unit {
        symbol: "m",
        quantity: Quantity::Position,
        factor: 1.0,
    },
    Unit {
        symbol: "mm",
        quantity: Quantity::Position,
        factor: 1e-3,
    },
    Unit {
        symbol: "um",
        quantity: Quantity::Position,
        factor: 1e-6,
    },
    Unit {
        symbol: "µm",
        quantity: Quantity::Position,
        factor: 1e-6,
    },
    Unit {
        symbol: "Pa",
        quantity: Quantity::Pressure,
        factor: 1.0,
    },
    Unit {
        symbol: "kPa",
        quantity: Quantity::Pressure,
        factor: 1e3,
    },
    Unit {
        symbol: "MPa",
        quantity: Quantity::Pressure,
        factor: 1e6,
    },
    Unit {
        symbol: "bar",
        quantity: Quantity::Pressure,
        factor: 1e5,
    },
    Unit {
        symbol: "psi",
        quantity: Quantity::Pressure,
        factor: PSI,
    },
    Unit {
        symbol: "N",
        quantity: Quantity::Force,
        factor: 1.0,
    },
    Unit {
        symbol: "kN",
        quantity: Quantity::Force,
        factor: 1e3,
    },
    Unit {
        symbol: "m/s",
        quantity: Quantity::Velocity,
        factor: 1.0,
    },
    Unit {
        symbol: "mm/s",
        quantity: Quantity::Velocity,
        factor: 1e-3,
    },
    Unit {
        symbol: "m/s^2",
        quantity: Quantity::Acceleration,
        factor: 1.0,
    },
    Unit {
        symbol: "rad",
        quantity: Quantity::Angle,
        factor: 1.0,
    },
    Unit {
        symbol: "deg",
        quantity: Quantity::Angle,
        factor: std::f64::consts::PI / 180.0,
    },
    Unit {
        symbol: "rad/s",
        quantity: Quantity::AngularSpeed,
        factor: 1.0,
    },
    Unit {
        symbol: "rpm",
        quantity: Quantity::AngularSpeed,
        factor: RPM,
    },
    Unit {
        symbol: "N m",
        quantity: Quantity::Torque,
        factor: 1.0,
    },
    Unit {
        symbol: "Nm",
        quantity: Quantity::Torque,
        factor: 1.0,
    },
    Unit {
        symbol: "V",
        quantity: Quantity::Voltage,
        factor: 1.0,
    },
    Unit {
        symbol: "mV",
        quantity: Quantity::Voltage,
        factor: 1e-3,
    },
    Unit {
        symbol: "A",
        quantity: Quantity::Current,
        factor: 1.0,
    },
    Unit {
        symbol: "mA",
        quantity: Quantity::Current,
        factor: 1e-3,
    },
    Unit {
        symbol: "s",
        quantity: Quantity::Time,
        factor: 1.0,
    },
    Unit {
        symbol: "ms",
        quantity: Quantity::Time,
        factor: 1e-3,
    },
    Unit {
        symbol: "m^3",
        quantity: Quantity::Volume,
        factor: 1.0,
    },
    Unit {
        symbol: "L",
        quantity: Quantity::Volume,
        factor: 1e-3,
    },
    Unit {
        symbol: "cm^3",
        quantity: Quantity::Volume,
        factor: 1e-6,
    },
    Unit {
        symbol: "m^3/s",
        quantity: Quantity::Flow,
        factor: 1.0,
    },
    Unit {
        symbol: "L/min",
        quantity: Quantity::Flow,
        factor: 1e-3 / 60.0,
    },
    Unit {
        symbol: "lpm",
        quantity: Quantity::Flow,
        factor: 1e-3 / 60.0,
    },
    Unit {
        symbol: "kg",
        quantity: Quantity::Mass,
        factor: 1.0,
    },
    Unit {
        symbol: "Hz",
        quantity: Quantity::Frequency,
        factor: 1.0,
    },
];

/// Looks up a unit symbol (exact match, surrounding blanks ignored).
pub fn parse_unit(symbol: &str) -> Option<Unit> {
    let s = symbol.trim();
    UNITS.iter().copied().find(|u| u.symbol == s)
}

/// The list of accepted unit symbols, for error messages.
pub fn known_units() -> String {
    UNITS
        .iter()
        .filter(|u| !matches!(u.symbol, "1" | "-" | "µm"))
        .map(|u| u.symbol)
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn converts_common_bench_units_to_si() {
        assert_eq!(parse_unit("mm").unwrap().factor, 1e-3);
        assert_eq!(parse_unit(" bar ").unwrap().factor, 1e5);
        assert!((parse_unit("psi").unwrap().factor * 1000.0 - 6.894757e6).abs() < 1.0);
        assert!(
            (parse_unit("rpm").unwrap().factor * 60.0 - 2.0 * std::f64::consts::PI).abs() < 1e-12
        );
        assert!(parse_unit("furlong").is_none());
    }

    #[test]
    fn quantity_names_round_trip() {
        for q in Quantity::ALL {
            assert_eq!(Quantity::from_name(q.name()), Some(q));
        }
    }
}
