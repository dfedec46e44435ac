//! Every broken input in tests/bad_inputs/ gets one readable line that says what and
//! where, a non-zero exit, no panic, and no output file.

mod common;

use std::process::Command;

#[test]
fn each_bad_input_gets_its_message() {
    let dir = common::root().join("tests/bad_inputs");
    let model = common::root().join("models/ddv_actuator.ron");
    let spec = std::fs::read_to_string(dir.join("expected.txt")).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    for line in spec
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
    {
        let parts: Vec<&str> = line.splitn(3, '|').map(str::trim).collect();
        let (file, how, expected) = (parts[0], parts[1], parts[2]);
        let path = dir.join(file).display().to_string();
        let out_file = tmp.path().join(format!("{file}.out.csv"));
        let out = out_file.display().to_string();
        let model = model.display().to_string();
        let args: Vec<&str> = match how {
            "check" => vec!["check", &path],
            "run" => vec!["run", &path, "-o", &out],
            "data" => vec!["run", &model, "--data", &path, "-o", &out],
            "map" => vec![
                "run",
                &model,
                "--data",
                &path,
                "--map",
                "x_cmd=nope",
                "-o",
                &out,
            ],
            other => panic!("unknown command kind {other}"),
        };
        let res = Command::new(env!("CARGO_BIN_EXE_servoscope"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&res.stderr);
        let ok = !res.status.success()
            && err.trim().lines().count() == 1
            && err.contains(expected)
            && !err.contains("panicked")
            && !out_file.exists();
        if !ok {
            failures.push(format!(
                "{file}: exit {:?}, stderr: {}",
                res.status.code(),
                err.trim()
            ));
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

/// 2 GiB data files (sparse, so the test writes almost nothing): refused from the first
/// megabytes with the same one-line messages, never read whole.
#[test]
fn two_gigabyte_files_are_streamed_and_refused_early() {
    let tmp = tempfile::tempdir().unwrap();
    let model = common::root().join("models/ddv_actuator.ron");
    let cases = [
        ("zeros.csv", &b""[..], "not a text CSV file"),
        (
            "no_line_breaks.csv",
            &b"t,x_cmd,f_load\n0,0,0\n"[..],
            "row 3: a line longer than 1 MiB",
        ),
    ];
    for (name, start, expected) in cases {
        let path = tmp.path().join(name);
        // Text past the first kilobyte (the text check), then a hole up to 2 GiB.
        let mut bytes = start.to_vec();
        if !start.is_empty() {
            bytes.resize(start.len() + 4096, b'0');
        }
        std::fs::write(&path, bytes).unwrap();
        let file = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
        file.set_len(2 << 30).unwrap();
        let out = tmp.path().join(format!("{name}.out.csv"));
        let res = Command::new(env!("CARGO_BIN_EXE_servoscope"))
            .arg("run")
            .arg(&model)
            .arg("--data")
            .arg(&path)
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&res.stderr);
        assert!(
            !res.status.success()
                && err.trim().lines().count() == 1
                && err.contains(expected)
                && !out.exists(),
            "{name}: exit {:?}, stderr: {}",
            res.status.code(),
            err.trim()
        );
    }
}

#[test]
fn a_saturation_without_limits_is_warned_about_and_passes_its_input_through() {
    let path = common::root().join("tests/bad_inputs/saturation_no_limits.ron");
    let servoscope = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_servoscope"))
            .args(args)
            .arg(&path)
            .output()
            .unwrap();
        assert!(out.status.success(), "{out:?}");
        (
            String::from_utf8_lossy(&out.stdout).to_string(),
            String::from_utf8_lossy(&out.stderr).to_string(),
        )
    };
    let warning =
        "block 'limit' (saturation): no limits given (lower, upper): it passes its input through";
    let (out, _) = servoscope(&["check"]);
    assert!(out.contains(&format!("warning     {warning}")), "{out}");
    let (out, err) = servoscope(&["run", "--t-end", "0.01"]);
    assert_eq!(err.trim(), format!("servoscope: warning: {warning}"));
    assert!(
        out.lines().nth(1).unwrap().ends_with(",5.000000000e6"),
        "{out}"
    );
}
