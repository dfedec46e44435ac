//! Long calls from Python: they run with the GIL released, report progress to an
//! optional Python callable and stop at Ctrl-C (a pending KeyboardInterrupt): a run
//! through its progress callback, the calls made of many runs through `interruptible`.

use crate::errors::OrPyErr;
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use servoscope_engine::{stop, Error};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::Mutex;
use std::time::Duration;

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

/// How often a long call looks for Ctrl-C.
const POLL: Duration = Duration::from_millis(50);

/// Runs `work` (a fit, a diagnosis, a comparison: many simulations) on a thread of its
/// own with the GIL released, looking for Ctrl-C meanwhile. A pending signal stops the
/// simulations under way (`servoscope_engine::stop`), waits for the work to drain and
/// is raised; a stop asked by another call during the work raises KeyboardInterrupt too,
/// since the result would rest on stopped simulations.
pub fn interruptible<T: Send>(
    py: Python<'_>,
    work: impl FnOnce() -> Result<T, Error> + Send,
) -> PyResult<T> {
    let stops_before = stop::count();
    let (result, signal) = py.allow_threads(|| {
        std::thread::scope(|scope| {
            let (done, finished) = mpsc::channel();
            let worker = std::thread::Builder::new()
                .stack_size(WORKER_STACK)
                .spawn_scoped(scope, move || {
                    let result = work();
                    let _ = done.send(());
                    result
                })
                .map_err(|e| Error::Usage(format!("cannot start a worker thread: {e}")));
            let worker = match worker {
                Ok(w) => w,
                Err(e) => return (Err(e), None),
            };
            let mut signal = None;
            while let Err(RecvTimeoutError::Timeout) = finished.recv_timeout(POLL) {
                if signal.is_none() {
                    if let Err(e) = Python::with_gil(|py| py.check_signals()) {
                        stop::request();
                        signal = Some(e);
                    }
                }
            }
            if signal.is_some() {
                stop::resume();
            }
            let result = worker
                .join()
                .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
            (result, signal)
        })
    });
    if let Some(e) = signal {
        return Err(e);
    }
    if stop::count() != stops_before {
        return Err(PyKeyboardInterrupt::new_err(
            "stopped: a Ctrl-C stopped the simulations this call rests on",
        ));
    }
    result.or_py()
}

/// The stack of a worker thread: as large as a main thread's, for deep model graphs.
const WORKER_STACK: usize = 8 << 20;
