//! # Servoscope block library
//!
//! One module per domain, plus the effect catalog. Blocks implement the engine's
//! [`servoscope_engine::Block`] trait and know nothing of solvers.

use servoscope_engine::Registry;

pub mod control;
pub mod effects;
pub mod electrical;
pub mod hydraulic;
pub mod mechanical;
pub mod sensors;
pub mod signal;
pub mod sources;

#[cfg(test)]
pub(crate) mod testkit;

#[cfg(test)]
mod catalog_tests;

/// The registry of every block kind in the library, in palette order.
pub fn registry() -> Registry {
    let mut r = Registry::new();
    sources::register(&mut r);
    signal::register(&mut r);
    control::register(&mut r);
    hydraulic::register(&mut r);
    mechanical::register(&mut r);
    electrical::register(&mut r);
    sensors::register(&mut r);
    r
}
