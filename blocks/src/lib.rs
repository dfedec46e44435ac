//! # Servoscope block library
//!
//! One module per domain, plus the effect catalog. Blocks implement the engine's
//! [`servoscope_engine::Block`] trait and know nothing of solvers.

use servoscope_engine::Registry;

pub mod hydraulic;
pub mod mechanical;

#[cfg(test)]
pub(crate) mod testkit;

/// The registry of every block kind in the library.
pub fn registry() -> Registry {
    let mut r = Registry::new();
    hydraulic::register(&mut r);
    mechanical::register(&mut r);
    r
}
