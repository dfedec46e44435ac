//! Electrical and motor blocks: brushed DC motor, BLDC drive (equivalent DC motor with
//! cascaded PI current and speed loops), averaged PWM H-bridge, DDV linear force motor.

pub mod drive;
pub mod motor;

pub use drive::{Bldc, HBridge};
pub use motor::{DcMotor, ForceMotor};

use servoscope_engine::registry::BuildFn;
use servoscope_engine::{BlockKind, Registry};

/// Adds the electrical kinds to `r`.
pub fn register(r: &mut Registry) {
    let kinds: [(&'static str, &'static str, BuildFn); 4] = [
        (
            "dc_motor",
            "PM brushed DC motor: L di/dt = v - R i - ke w, J dw/dt = kt i - b w - T_load",
            motor::build_dc_motor,
        ),
        (
            "bldc",
            "BLDC drive: equivalent DC motor with PI current and speed loops, current limit",
            drive::build_bldc,
        ),
        (
            "h_bridge",
            "averaged PWM H-bridge: duty in [-1, 1] -> voltage",
            drive::build_h_bridge,
        ),
        (
            "force_motor",
            "DDV linear force motor: coil R-L, force = kf i",
            motor::build_force_motor,
        ),
    ];
    for (name, summary, build) in kinds {
        r.add(BlockKind {
            name,
            category: "electrical",
            summary,
            build,
        });
    }
}
