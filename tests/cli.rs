//! The command line as a user meets it: real files in, one-line errors out, nothing
//! lost or overwritten.

mod common;

use common::{root, servoscope};
use std::path::Path;

fn model() -> String {
    root().join("models/ddv_actuator.ron").display().to_string()
}

#[test]
fn check_summarises_the_reference_model() {
    let (ok, out, _) = servoscope(&["check", &model()], &root());
    assert!(ok);
    assert!(
        out.contains("states      7") && out.contains("uncertain   beta, Cd, wn, M, B"),
        "{out}"
    );
    // The fastest mode where the run starts, and Euler's limit for it: the closed form
    // |1 + hλ| <= 1  <=>  h <= 2 |Re λ| / |λ|^2.
    let mode = out
        .split("fastest     λ = ")
        .nth(1)
        .expect("a fastest mode");
    let nums: Vec<f64> = mode
        .split([' ', 'i'])
        .take(3)
        .filter_map(|w| w.parse().ok())
        .collect();
    let (re, im) = (nums[0], nums.get(1).copied().unwrap_or(0.0));
    let euler: f64 = out
        .split("stable step euler ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .expect("an Euler step");
    let want = 2.0 * re.abs() / (re * re + im * im);
    assert!(
        (euler / want - 1.0).abs() < 2e-3,
        "{euler} vs {want}: {out}"
    );
}

#[test]
fn run_drives_inports_from_a_semicolon_csv_with_units_and_writes_si() {
    let dir = tempfile::tempdir().unwrap();
    let mut csv = String::from("time [ms];x_cmd [mm];f_load [kN]\n");
    for k in 0..=200 {
        csv.push_str(&format!("{};{};0\n", k, if k >= 10 { "1,0" } else { "0" }));
    }
    std::fs::write(dir.path().join("bench.csv"), csv).unwrap();
    let (ok, _, err) = servoscope(
        &["run", &model(), "--data", "bench.csv", "-o", "out.csv"],
        dir.path(),
    );
    assert!(ok, "{err}");
    let text = std::fs::read_to_string(dir.path().join("out.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), "t,x,xv,pa,pb,u");
    let last: Vec<f64> = lines
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert!(
        (last[0] - 0.2).abs() < 1e-12,
        "ends at the data's last time stamp"
    );
    assert!(
        (last[1] - 1e-3).abs() < 2e-5,
        "x settles at the 1 mm command, in metres: {}",
        last[1]
    );
}

#[test]
fn errors_are_one_line_and_leave_existing_outputs_alone() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("keep.csv"), "precious").unwrap();
    std::fs::write(dir.path().join("bad.csv"), "t,x_cmd\n0,0\n0.001,abc\n").unwrap();
    let (ok, _, err) = servoscope(
        &["run", &model(), "--data", "bad.csv", "-o", "keep.csv"],
        dir.path(),
    );
    assert!(!ok);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("bad.csv") && err.contains("row 3") && err.contains("abc"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("keep.csv")).unwrap(),
        "precious"
    );
    let (ok, _, err) = servoscope(&["check", "missing.ron"], dir.path());
    assert!(
        !ok && err.contains("missing.ron") && !err.contains("panicked"),
        "{err}"
    );
    let (ok, _, err) = servoscope(&["run", &model(), "--set", "bta=1e9"], dir.path());
    assert!(!ok && err.contains("did you mean 'beta'"), "{err}");
    // A held parameter the fit could not have moved is refused before anything runs.
    std::fs::write(dir.path().join("cmd.csv"), "t,x_cmd\n0,0\n0.01,0\n").unwrap();
    let (ok, _, err) = servoscope(
        &[
            "apply",
            &model(),
            "--effect",
            "sensor_lag",
            "--hold",
            "bta",
            "--data",
            "cmd.csv",
            "-o",
            "held.ron",
        ],
        dir.path(),
    );
    assert!(
        !ok && err.trim().lines().count() == 1
            && err.contains("cannot hold 'bta': the model has no such parameter"),
        "{err}"
    );
    assert!(!dir.path().join("held.ron").exists());
    // Values that do not parse are refused before anything runs, in one line.
    for (args, expected) in [
        (vec!["run", "m.ron", "--set", "beta"], "NAME=VALUE"),
        (vec!["run", "m.ron", "--map", "x_cmd"], "NAME=COLUMN"),
        (
            vec!["apply", "m.ron", "--effect", "sensor_lgs", "-o", "x.ron"],
            "did you mean 'sensor_lag'",
        ),
        (
            vec!["diagnose", "m.ron", "--only", "sensor_lag,nope"],
            "unknown effect 'nope'",
        ),
    ] {
        let (ok, _, err) = servoscope(&args, dir.path());
        assert!(
            !ok && err.trim().lines().count() == 1 && err.contains(expected),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn fit_never_overwrites_its_input_model() {
    let dir = tempfile::tempdir().unwrap();
    let m = dir.path().join("m.ron");
    std::fs::copy(root().join("models/ddv_actuator.ron"), &m).unwrap();
    let before = std::fs::read_to_string(&m).unwrap();
    std::fs::write(
        dir.path().join("d.csv"),
        "t,x_cmd,x\n0,0,0\n0.001,0,0\n0.002,0,0\n0.003,0,0\n0.004,0,0\n0.005,0,0\n",
    )
    .unwrap();
    let (ok, _, err) = servoscope(
        &[
            "fit", "m.ron", "--data", "d.csv", "--params", "beta", "-o", "m.ron",
        ],
        dir.path(),
    );
    assert!(!ok && err.contains("refusing to overwrite"), "{err}");
    assert_eq!(std::fs::read_to_string(&m).unwrap(), before);
}

#[test]
fn bode_prints_the_linearised_closed_loop_response() {
    let (ok, out, err) = servoscope(
        &[
            "bode",
            &model(),
            "--from",
            "x_cmd",
            "--to",
            "x",
            "--f-lo",
            "6",
            "--f-hi",
            "10",
            "--points",
            "2",
        ],
        &root(),
    );
    assert!(ok, "{err}");
    let rows: Vec<Vec<f64>> = out
        .lines()
        .filter_map(|l| {
            l.split_whitespace()
                .map(|v| v.parse().ok())
                .collect::<Option<Vec<f64>>>()
        })
        .filter(|r| r.len() == 3)
        .collect();
    assert_eq!(rows.len(), 2, "{out}");
    // reference: about -0.35 dB / -60 deg at 6 Hz and -1.7 dB / -104 deg at 10 Hz
    assert!(
        (rows[0][1] + 0.35).abs() < 0.05 && (rows[0][2] + 60.0).abs() < 2.0,
        "{out}"
    );
    assert!(
        (rows[1][1] + 1.7).abs() < 0.1 && (rows[1][2] + 104.0).abs() < 2.0,
        "{out}"
    );
}

/// `x_cmd` steps to 1 mm at 10 ms; 150 ms at 1 kHz. The measured file adds the model's
/// `x` from `truth` (a CSV written by `run`).
fn step_command() -> String {
    let mut text = String::from("t,x_cmd,f_load\n");
    for i in 0..=150 {
        let t = i as f64 * 1e-3;
        text += &format!("{t:.3},{},0\n", if t >= 0.01 { 1e-3 } else { 0.0 });
    }
    text
}

fn with_measured_x(cmd: &str, truth: &str) -> String {
    cmd.lines()
        .zip(truth.lines())
        .map(|(c, t)| format!("{c},{}\n", t.split(',').nth(1).unwrap()))
        .collect()
}

/// Runs a command line (words split on spaces; MODEL is `model`) in `dir`, asserting
/// that it succeeds; returns its standard output.
fn succeed(line: &str, model: &str, dir: &Path) -> String {
    let args: Vec<&str> = line
        .split_whitespace()
        .map(|w| if w == "MODEL" { model } else { w })
        .collect();
    let (ok, out, err) = servoscope(&args, dir);
    assert!(ok, "{line}: {err}");
    out
}

#[test]
fn apply_keeps_the_model_history_and_the_report_draws_it_as_the_ladder() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let model = model();
    let run = |line: &str| succeed(line, &model, p);
    std::fs::write(p.join("cmd.csv"), step_command()).unwrap();
    // Measurements with a 10 ms sensor lag the reference model lacks.
    run("apply MODEL --effect sensor_lag --data cmd.csv -o lag.ron");
    run("run lag.ron --data cmd.csv --set sensor_tau_s=0.01 -o truth.csv");
    let truth = std::fs::read_to_string(p.join("truth.csv")).unwrap();
    std::fs::write(
        p.join("bench.csv"),
        with_measured_x(&step_command(), &truth),
    )
    .unwrap();

    run("apply MODEL --effect sensor_lag --data bench.csv -o v1.ron");
    run("apply v1.ron --effect control_delay --data bench.csv -o v2.ron");
    let history = |f: &str| {
        servoscope_engine::load::load_diagram(&p.join(f))
            .unwrap()
            .history
    };
    let (v1, v2) = (history("v1.ron"), history("v2.ron"));
    let labels: Vec<&str> = v2.iter().map(|v| v.label.as_str()).collect();
    assert_eq!(
        labels,
        [
            "baseline",
            "+sensor_lag on sensor",
            "+control_delay on controller"
        ]
    );
    assert_eq!(&v2[..2], &v1[..]);
    assert!(v2.iter().all(|v| v.data == "bench"));
    assert!(
        v1[0].error_percent > 5.0 && v1[1].error_percent < 0.05,
        "{v1:?}"
    );

    let out = run("diagnose v2.ron --data bench.csv --only sensor_lag --report rep");
    assert!(
        out.contains("history on these experiments: baseline"),
        "{out}"
    );
    let ladder = std::fs::read_to_string(p.join("rep/ladder_00.svg")).unwrap();
    for label in [
        "baseline",
        "+sensor_lag on sensor",
        "+control_delay on controller",
        "calibrated",
    ] {
        assert!(ladder.contains(label), "{label} missing from the ladder");
    }
}

/// The error of a line of `diagnose` or `apply` output that starts with `prefix` and
/// then gives a percentage: "baseline     error 1.2345 %", "error 1.2345 % -> ...".
fn percent_after(out: &str, prefix: &str) -> f64 {
    let line = out
        .lines()
        .find(|l| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("no line '{prefix}' in {out}"));
    let words: Vec<&str> = line.split_whitespace().collect();
    let at = words.iter().position(|w| *w == "error").unwrap() + 1;
    words[at].parse().unwrap()
}

#[test]
fn set_reaches_the_model_that_diagnose_and_apply_start_from() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let model = model();
    let run = |line: &str| succeed(line, &model, p);
    // Measurements of the reference actuator with half its position gain (Kp has no
    // bounds: no calibration moves it).
    std::fs::write(p.join("cmd.csv"), step_command()).unwrap();
    run("run MODEL --data cmd.csv --set Kp=2000 -o truth.csv");
    let truth = std::fs::read_to_string(p.join("truth.csv")).unwrap();
    std::fs::write(
        p.join("bench.csv"),
        with_measured_x(&step_command(), &truth),
    )
    .unwrap();

    let diagnose = "diagnose MODEL --data bench.csv --only sensor_lag";
    let nominal = percent_after(&run(diagnose), "baseline");
    let set = percent_after(&run(&format!("{diagnose} --set Kp=2000")), "baseline");
    assert!(
        nominal > 1.0 && set < 1e-3,
        "nominal {nominal} %, set {set} %"
    );

    let out = run("apply MODEL --effect sensor_lag --data bench.csv --set Kp=2000 -o lag.ron");
    let before = percent_after(&out, "error");
    assert!(before < 1e-3, "{out}");
    let lag = servoscope_engine::load::load_diagram(&p.join("lag.ron")).unwrap();
    assert_eq!(lag.parameters["Kp"].value, 2000.0.into());
    assert!(lag.history[0].error_percent < 1e-3, "{:?}", lag.history);
}

/// Data whose columns drive none of the model's inports stop every command that plays
/// data into the model, before any simulation; a file that drives only some of them
/// runs with a warning that names the others.
#[test]
fn data_that_drive_no_inport_are_refused_and_partial_data_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    std::fs::copy(
        root().join("tests/bad_inputs/undriven.csv"),
        p.join("undriven.csv"),
    )
    .unwrap();
    let model = model();
    for cmd in [
        "run MODEL --data undriven.csv -o out.csv",
        "compare MODEL --data undriven.csv",
        "fit MODEL --data undriven.csv -o fitted.ron",
        "diagnose MODEL --data undriven.csv",
        "apply MODEL --effect sensor_lag --data undriven.csv -o applied.ron",
    ] {
        let args: Vec<&str> = cmd
            .split_whitespace()
            .map(|w| if w == "MODEL" { model.as_str() } else { w })
            .collect();
        let (ok, _, err) = servoscope(&args, p);
        assert!(!ok, "{cmd} accepted data that drive nothing");
        assert_eq!(err.trim().lines().count(), 1, "{cmd}: {err}");
        assert!(
            err.contains("inports: x_cmd, f_load; columns: time, command")
                && err.contains("--map x_cmd=COLUMN"),
            "{cmd}: {err}"
        );
    }
    assert!(["out.csv", "fitted.ron", "applied.ron"]
        .iter()
        .all(|f| !p.join(f).exists()));

    std::fs::write(
        p.join("x_only.csv"),
        "t,x_cmd\n0,0\n0.01,0.001\n0.02,0.001\n",
    )
    .unwrap();
    let (ok, _, err) = servoscope(&["run", &model, "--data", "x_only.csv", "-o", "out.csv"], p);
    assert!(ok, "{err}");
    assert!(
        err.contains(
            "warning: x_only.csv: no column drives this inport, kept at the default: f_load = 0 N"
        ),
        "{err}"
    );
}

#[test]
fn codegen_writes_the_committed_kernel_and_overwrites_only_kernels() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("kernel.rs");
    let rel = "models/ddv_actuator.ron";
    let (ok, msg, err) = servoscope(&["codegen", rel, "-o", out.to_str().unwrap()], &root());
    assert!(ok, "{err}");
    assert!(msg.contains("8 blocks, 7 states"), "{msg}");
    let written = std::fs::read_to_string(&out).unwrap();
    let committed = std::fs::read_to_string(root().join("benches/kernels/ddv_actuator.rs"));
    assert_eq!(written, committed.unwrap());
    // Regenerating over a kernel is fine; over anything else it is refused.
    assert!(servoscope(&["codegen", rel, "-o", out.to_str().unwrap()], &root()).0);
    let notes = dir.path().join("notes.rs");
    std::fs::write(&notes, "fn main() {}\n").unwrap();
    let (ok, _, err) = servoscope(&["codegen", rel, "-o", notes.to_str().unwrap()], &root());
    assert!(!ok);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("not a generated kernel"), "{err}");
    assert_eq!(std::fs::read_to_string(&notes).unwrap(), "fn main() {}\n");
}

/// The first column of a run's CSV output.
fn times(csv: &str) -> Vec<f64> {
    csv.lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect()
}

#[test]
fn output_interval_is_apart_from_the_data_stamps_and_the_solver_step() {
    let dir = tempfile::tempdir().unwrap();
    let csv: String = std::iter::once("t,x_cmd\n".to_string())
        .chain((0..=100).map(|k| format!("{},{}\n", k as f64 * 2e-3, k / 50)))
        .collect();
    std::fs::write(dir.path().join("step.csv"), csv).unwrap();
    let m = model();
    let run = |extra: &[&str]| {
        let mut args = vec!["run", &m, "--data", "step.csv"];
        args.extend_from_slice(extra);
        let (ok, out, err) = servoscope(&args, dir.path());
        assert!(ok, "{err}");
        times(&out)
    };
    // Without an interval: the data's 2 ms stamps.
    let stamps = run(&[]);
    assert_eq!(stamps.len(), 101);
    assert!((stamps[1] - 2e-3).abs() < 1e-12);
    // With one: that grid over the data's span, whatever the solver's step.
    let grid = run(&["--output-dt", "5 ms", "--solver", "rk4", "--dt", "1e-5"]);
    assert_eq!(grid.len(), 41, "{grid:?}");
    assert!(grid
        .iter()
        .enumerate()
        .all(|(k, t)| (t - k as f64 * 5e-3).abs() < 1e-12));
    // A suite entry's interval, and the command line's winning over it.
    std::fs::write(
        dir.path().join("suite.ron"),
        r#"Suite(experiments: [(name: "s", file: "step.csv", output_dt: 0.01)])"#,
    )
    .unwrap();
    let suite = |extra: &[&str]| {
        let mut args = vec!["run", &m, "--suite", "suite.ron"];
        args.extend_from_slice(extra);
        let (ok, out, err) = servoscope(&args, dir.path());
        assert!(ok, "{err}");
        times(&out).len()
    };
    assert_eq!(suite(&[]), 21);
    assert_eq!(suite(&["--output-dt", "0.05"]), 5);
    let (ok, _, err) = servoscope(&["run", &m, "--output-dt=-1"], dir.path());
    assert!(
        !ok && err.contains("must be a positive time in seconds, got -1"),
        "{err}"
    );
}
