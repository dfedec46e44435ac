//! Signal sources: constant, step, ramp, sine, square, log/linear chirp, the seeded
//! random pulse train of Brito's bench and the playback of a (t, value) table.

pub mod basic;
pub mod playback;
pub mod pulse;
pub mod sweep;

pub use basic::{Constant, Ramp, Sine, Square, Step, StepExp};
pub use playback::Playback;
pub use pulse::PulseTrain;
pub use sweep::Chirp;

use servoscope_engine::{BlockKind, Registry};

/// Adds the source kinds to `r`.
pub fn register(r: &mut Registry) {
    let kinds = [
        (
            "constant",
            "y = value",
            basic::build_constant as servoscope_engine::registry::BuildFn,
        ),
        (
            "step",
            "y = before for t < t0, after from t0 on",
            basic::build_step,
        ),
        (
            "ramp",
            "y = offset + slope * max(t - t0, 0)",
            basic::build_ramp,
        ),
        (
            "sine",
            "y = offset + amplitude * sin(2 pi freq t + phase)",
            basic::build_sine,
        ),
        (
            "step_exp",
            "step with exponential approach: after + (before - after) exp(-(t - t0)/tau)",
            basic::build_step_exp,
        ),
        ("square", "square wave with duty cycle", basic::build_square),
        (
            "chirp",
            "swept sine (log or linear), with instantaneous frequency",
            sweep::build,
        ),
        (
            "pulse_train",
            "seeded random pulse train (random levels and widths)",
            pulse::build,
        ),
        (
            "playback",
            "table of (time, value), linear interpolation, held at the ends",
            playback::build,
        ),
    ];
    for (name, summary, build) in kinds {
        r.add(BlockKind {
            name,
            category: "sources",
            summary,
            build,
        });
    }
}
