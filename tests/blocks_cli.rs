//! `servoscope blocks`: the library as its blocks declare themselves.

mod common;

use std::process::{Command, Stdio};

fn servoscope(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_servoscope"))
        .args(args)
        .output()
        .expect("runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

#[test]
fn lists_every_kind_with_ports_and_parameter_units() {
    let (ok, out, err) = servoscope(&["blocks"]);
    assert!(ok, "{err}");
    for kind in servoscope_blocks::registry().kinds() {
        assert!(
            out.lines()
                .any(|l| l.starts_with(&format!("{} (", kind.name))),
            "{} is missing",
            kind.name
        );
    }
    // One kind: its ports with quantity and unit, its parameters with unit and default.
    let (ok, out, _) = servoscope(&["blocks", "cylinder"]);
    assert!(ok);
    let line = |start: &str| {
        out.lines()
            .find(|l| l.trim_start().starts_with(start))
            .unwrap_or_else(|| panic!("no line for {start} in\n{out}"))
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ")
    };
    assert_eq!(line("qa "), "qa flow [m^3/s] flow into chamber A");
    assert_eq!(
        line("f "),
        "f force [N] hydraulic force on the piston, ap pa - ab pb"
    );
    assert_eq!(line("ap "), "ap 0.0013 m^2 piston area, side A");
    assert_eq!(line("c_l "), "c_l 0 m^3/(s Pa) leakage across the piston");
    // Limits that are not given read as none, not as a huge number.
    let (_, out, _) = servoscope(&["blocks", "saturation"]);
    assert!(out.contains("lower") && out.contains(" none "), "{out}");
}

#[test]
fn an_unknown_kind_gets_did_you_mean() {
    let (ok, out, err) = servoscope(&["blocks", "cylindr"]);
    assert!(!ok && out.is_empty());
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("unknown block kind 'cylindr' (did you mean 'cylinder'?)"),
        "{err}"
    );
}

#[test]
fn a_closed_pipe_ends_quietly() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_servoscope"))
        .arg("blocks")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success() && err.is_empty(),
        "{:?}: {err}",
        out.status
    );
}
