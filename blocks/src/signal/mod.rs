//! Signal and math blocks: gain, sum, product, abs, sign, math functions, switches,
//! static nonlinearities,
//! stateful nonlinearities (rate limiter, backlash, relay), lookup tables, and the
//! delay/sampling blocks (transport delay, zero-order hold, unit delay).

pub mod common;
pub mod delay;
pub mod function;
pub mod lookup;
pub mod math;
pub mod nonlinear;
pub mod switch;

pub use delay::{TransportDelay, UnitDelay, Zoh};
pub use lookup::{Lookup1d, Lookup2d};
pub use math::{Abs, Gain, Product, Sign, Sum};
pub use nonlinear::{Backlash, DeadZone, Quantizer, RateLimiter, Relay, Saturation};

use servoscope_engine::registry::BuildFn;
use servoscope_engine::{BlockKind, Registry};

/// Adds the signal kinds to `r`.
pub fn register(r: &mut Registry) {
    let kinds: [(&'static str, &'static str, BuildFn); 19] = [
        ("gain", "y = k u", math::build_gain),
        (
            "sum",
            "y = sum of +-u_i, signs given as text like \"+-\"",
            math::build_sum,
        ),
        (
            "product",
            "y = product of u_i (or quotient, ops like \"*/\")",
            math::build_product,
        ),
        ("abs", "y = |u|", math::build_abs),
        (
            "math",
            "y = an expression of the inputs (sqrt, abs, sign, min, max, exp, ...)",
            function::build,
        ),
        (
            "switch",
            "y = the input selected by a parameter or a control input",
            switch::build,
        ),
        (
            "sign",
            "y = sign(u), optional dead band or smoothing",
            math::build_sign,
        ),
        (
            "saturation",
            "y = clamp(u, lower, upper)",
            nonlinear::build_saturation,
        ),
        (
            "dead_zone",
            "zero output inside [lower, upper], shifted outside",
            nonlinear::build_dead_zone,
        ),
        (
            "rate_limiter",
            "limits the output slew rate",
            nonlinear::build_rate_limiter,
        ),
        (
            "backlash",
            "play of total width between input and output",
            nonlinear::build_backlash,
        ),
        (
            "relay",
            "bang-bang with hysteresis (on_at / off_at)",
            nonlinear::build_relay,
        ),
        (
            "quantizer",
            "y = quantum * round(u / quantum)",
            nonlinear::build_quantizer,
        ),
        (
            "lookup_1d",
            "1-D table, linear interpolation, clamped ends",
            lookup::build_1d,
        ),
        (
            "lookup_2d",
            "2-D table, bilinear interpolation, clamped ends",
            lookup::build_2d,
        ),
        (
            "transport_delay",
            "pure time delay y(t) = u(t - delay)",
            delay::build_transport_delay,
        ),
        ("zoh", "zero-order hold (sample and hold)", delay::build_zoh),
        (
            "unit_delay",
            "y(k) = u(k - 1) at a fixed sample time",
            delay::build_unit_delay,
        ),
        (
            "memory",
            "y = u at the previous accepted step",
            delay::build_memory,
        ),
    ];
    for (name, summary, build) in kinds {
        r.add(BlockKind {
            name,
            category: "signal",
            summary,
            build,
        });
    }
}

#[cfg(test)]
mod catalog_tests;
