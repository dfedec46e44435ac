//! # Servoscope editor
//!
//! A desktop block-diagram editor over the engine: the engine compiles, simulates and
//! compares; the editor only edits diagrams ([`edit`], [`document`]) and shows what the
//! engine returns. Modules are one job each; [`app::App`] ties them into panels.

pub mod app;
pub mod canvas;
pub mod diagnose;
pub mod dialogs;
pub mod document;
pub mod edit;
pub mod files;
pub mod inspector;
pub mod measure;
pub mod navigate;
pub mod palette;
pub mod picker;
pub mod ports;
pub mod runner;
pub mod scopes;
pub mod tuning;

pub use app::App;
