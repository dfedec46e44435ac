//! JSON files of plans, parts and results: read with the file named in the error,
//! written atomically.

use serde::{Deserialize, Serialize};
use servoscope_engine::atomic_file::atomic_write;
use servoscope_engine::error::{Error, Result};
use std::path::Path;

/// Reads `path` as `what` (a phrase for the error: "a diagnosis plan").
pub fn read_json<T: for<'de> Deserialize<'de>>(path: &Path, what: &str) -> Result<T> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::Load(format!("{}: cannot read: {e}", path.display())))?;
    serde_json::from_str(&text)
        .map_err(|e| Error::Load(format!("{}: not {what}: {e}", path.display())))
}

/// Writes `value` as pretty JSON, atomically.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| Error::Usage(format!("{}: cannot write: {e}", path.display())))?;
    atomic_write(path, text.as_bytes())
}
