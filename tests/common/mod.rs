//! Shared helpers of the end-to-end tests.
#![allow(dead_code)]

pub mod pump;

use servoscope_engine::Model;
use std::path::{Path, PathBuf};

/// Runs the CLI in `dir`: whether it succeeded, its stdout and its stderr.
pub fn servoscope(args: &[&str], dir: &Path) -> (bool, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_servoscope"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The shared reference material, or None (with a message) when it is absent.
pub fn shared(sub: &str) -> Option<PathBuf> {
    let p = root().join("../shared").join(sub);
    if p.exists() {
        Some(p)
    } else {
        eprintln!(
            "skipped: {} is absent (the shared reference material is not next to this checkout)",
            p.display()
        );
        None
    }
}

pub fn ddv() -> Model {
    Model::load(&root().join("models/ddv_actuator.ron")).expect("models/ddv_actuator.ron loads")
}

pub fn nrmse(reference: &[f64], sim: &[f64]) -> f64 {
    let n = reference.len().min(sim.len());
    let se: f64 = (0..n).map(|i| (reference[i] - sim[i]).powi(2)).sum();
    let (lo, hi) = reference
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    (se / n as f64).sqrt() / (hi - lo)
}

pub fn exists(p: &Path) -> bool {
    p.exists()
}
