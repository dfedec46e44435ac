//! Stopping the simulations under way from outside them, for an interactive front end
//! (Ctrl-C in Python): after [`request`], every simulation ends at its next progress
//! report with [`SimError::Cancelled`](crate::error::SimError::Cancelled), so that the
//! work built on many of them (a fit, a diagnosis) drains quickly; [`resume`] lets them
//! run again. [`count`] tells a caller whether a stop fell during its work, whose result
//! is then not to be trusted.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

static STOPPING: AtomicBool = AtomicBool::new(false);
static STOPS: AtomicU64 = AtomicU64::new(0);

/// Asks every simulation under way, and every one started until [`resume`], to stop.
pub fn request() {
    STOPS.fetch_add(1, Ordering::SeqCst);
    STOPPING.store(true, Ordering::SeqCst);
}

/// Lets simulations run again.
pub fn resume() {
    STOPPING.store(false, Ordering::SeqCst);
}

/// True between [`request`] and [`resume`].
pub fn requested() -> bool {
    STOPPING.load(Ordering::Relaxed)
}

/// How many stops were requested so far.
pub fn count() -> u64 {
    STOPS.load(Ordering::SeqCst)
}
