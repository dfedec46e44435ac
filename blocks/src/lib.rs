//! # Servoscope block library
//!
//! One module per domain, plus the effect catalog. Blocks implement the engine's
//! [`servoscope_engine::Block`] trait and know nothing of solvers.

use servoscope_engine::Registry;

#[cfg(test)]
pub(crate) mod testkit;

/// The registry of every block kind in the library.
pub fn registry() -> Registry {
    Registry::new()
}
