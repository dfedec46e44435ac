//! Long calls from Python: they run with the GIL released, report progress to an
//! optional Python callable and stop at Ctrl-C (a pending KeyboardInterrupt).

use pyo3::prelude::*;
use std::sync::Mutex;

/// The progress of a simulation: passes the fraction done to `callback` and asks for
/// cancellation when Python has a signal pending (Ctrl-C) or the callback raised.
pub struct SimProgress {
    callback: Option<PyObject>,
    /// The exception that stopped the run, to re-raise once it has returned.
    pub stopped_by: Option<PyErr>,
}

impl SimProgress {
    pub fn new(callback: Option<PyObject>) -> Self {
        SimProgress {
            callback,
            stopped_by: None,
        }
    }

    /// Called by the engine now and then; false cancels the run.
    pub fn report(&mut self, fraction: f64) -> bool {
        Python::with_gil(|py| {
            let result = py.check_signals().and_then(|()| match &self.callback {
                Some(cb) => cb.call1(py, (fraction,)).map(drop),
                None => Ok(()),
            });
            match result {
                Ok(()) => true,
                Err(e) => {
                    self.stopped_by = Some(e);
                    false
                }
            }
        })
    }

    /// The result of the run, or the exception that stopped it.
    pub fn finish<T>(self, result: PyResult<T>) -> PyResult<T> {
        match self.stopped_by {
            Some(e) => Err(e),
            None => result,
        }
    }
}

/// Status lines of a fit or diagnosis (called from worker threads too) for `callback`;
/// a failing callback is dropped, the work goes on.
pub struct StatusLines {
    callback: Mutex<Option<PyObject>>,
}

impl StatusLines {
    pub fn new(callback: Option<PyObject>) -> Self {
        StatusLines {
            callback: Mutex::new(callback),
        }
    }

    pub fn line(&self, text: &str) {
        let Ok(mut guard) = self.callback.lock() else {
            return;
        };
        let Some(cb) = guard.as_ref() else {
            return;
        };
        let failed = Python::with_gil(|py| cb.call1(py, (text.trim(),)).is_err());
        if failed {
            *guard = None;
        }
    }
}
