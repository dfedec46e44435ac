//! # Servoscope editor
//!
//! A desktop block-diagram editor over the engine: the engine compiles, simulates and
//! compares; the editor only edits diagrams ([`edit`], [`document`]) and shows what the
//! engine returns. Modules are one job each. Panels read [`app::App`] and send
//! [`command::Command`]s; the app applies them in one place at the end of the frame.

pub mod app;
pub mod canvas;
pub mod command;
pub mod diagnose;
pub mod document;
pub mod edit;
pub mod files;
pub mod inspector;
pub mod measure;
pub mod measurement_page;
pub mod menus;
pub mod navigate;
pub mod palette;
pub mod picker;
pub mod ports;
pub mod prompts;
pub mod routing;
pub mod runner;
pub mod scopes;
pub mod status_bar;
pub mod symbols;
pub mod tuning;
pub mod welcome;
pub mod wires;

pub use app::App;
pub use command::Command;
