//! The Python exceptions of the package and the engine errors they carry: one class per
//! kind of engine error, all under `ServoscopeError`, each with the CLI's one-line message.

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use servoscope_engine::{Error, SimError};

create_exception!(
    servoscope,
    ServoscopeError,
    PyException,
    "Any error Servoscope reports: the message is the CLI's one line."
);
create_exception!(
    servoscope,
    ModelError,
    ServoscopeError,
    "A model that does not load or compile (file, line, block, parameter)."
);
create_exception!(
    servoscope,
    DataError,
    ServoscopeError,
    "Measurements that cannot be used (file or array, row, column)."
);
create_exception!(
    servoscope,
    SimulationError,
    ServoscopeError,
    "A simulation that stopped (time, block, state)."
);
create_exception!(
    servoscope,
    UsageError,
    ServoscopeError,
    "A request that makes no sense (an unknown name, a bad option)."
);

/// The Python exception of an engine error, with the message the CLI prints after
/// `servoscope: error: `.
pub fn to_py(e: Error) -> PyErr {
    let line = e.to_string().replace('\n', " ");
    match e {
        Error::Load(_) | Error::Compile(_) => ModelError::new_err(line),
        Error::Data(_) => DataError::new_err(line),
        Error::Sim(SimError::Cancelled { .. }) => {
            pyo3::exceptions::PyKeyboardInterrupt::new_err(line)
        }
        Error::Sim(_) => SimulationError::new_err(line),
        Error::Usage(_) => UsageError::new_err(line),
    }
}

/// Engine results as Python results.
pub trait OrPyErr<T> {
    fn or_py(self) -> PyResult<T>;
}

impl<T> OrPyErr<T> for Result<T, Error> {
    fn or_py(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}

/// Adds the exception classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ServoscopeError", py.get_type::<ServoscopeError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("DataError", py.get_type::<DataError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    m.add("UsageError", py.get_type::<UsageError>())?;
    Ok(())
}
