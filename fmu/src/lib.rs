//! # FMI co-simulation for Servoscope models
//!
//! One generic shared library serves every exported model: at instantiation it loads the
//! model from the FMU's `resources/model.ron` and advances it with the engine's own
//! solver ([`servoscope_engine::CoSimulation`]). Exporting is writing a description and
//! zipping it with that library and the model; it needs no compiler.
//!
//! - [`variables`]: the FMU's variables and value references, from the model;
//! - [`description`]: `modelDescription.xml` (FMI 3.0 and 2.0) and the stable token;
//! - [`export`]: the `.fmu` archive;
//! - `instance`, `fmi3`, `fmi2`: the runtime behind the C interfaces.

pub mod archive;
pub mod description;
pub mod export;
mod ffi;
mod fmi2;
mod fmi3;
pub mod import;
pub mod instance;
pub mod si;
pub mod variables;

pub use description::FmiVersion;
