//! Sensors: a generic transducer with gain, offset, first-order lag, seeded noise and
//! quantisation (LVDT, pressure transducer, linear encoder).

pub mod transducer;

pub use transducer::Sensor;

use servoscope_engine::{BlockKind, Registry};

/// Adds the sensor kinds to `r`.
pub fn register(r: &mut Registry) {
    r.add(BlockKind {
        name: "sensor",
        category: "sensors",
        summary: "y = gain * x_m + offset (+ noise, quantised); x_m = x or a first-order lag of x",
        build: transducer::build,
    });
}
