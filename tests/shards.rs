//! Jobs split over shards: a diagnosis's candidates screened, or a multi-start fit's
//! starts fitted, in 1, 2 or 7 shards and merged give the unsharded result byte for
//! byte; merge refuses a missing or repeated item and a part of another plan.

mod common;

use std::path::Path;
use std::process::Command;

fn ok(args: &[&str], dir: &Path) -> String {
    let (ok, out, err) = common::servoscope(args, dir);
    assert!(ok, "{args:?}: {err}");
    out
}

fn refused(args: &[&str], dir: &Path) -> String {
    let (ok, _, err) = common::servoscope(args, dir);
    assert!(!ok, "{args:?} should fail");
    err
}

/// `x_cmd` steps to `amplitude` at 10 ms; 150 ms at 1 kHz.
fn command(amplitude: f64) -> String {
    let mut text = String::from("t,x_cmd,f_load\n");
    for i in 0..=150 {
        let t = i as f64 * 1e-3;
        text += &format!("{t:.3},{},0\n", if t >= 0.01 { amplitude } else { 0.0 });
    }
    text
}

/// Measurements of a rig with a 10 ms sensor lag the model lacks: two steps, `x` with
/// 2 um of uniform noise from a fixed linear congruential stream.
fn bench(dir: &Path, model: &str) {
    std::fs::write(dir.join("a_cmd.csv"), command(1e-3)).unwrap();
    std::fs::write(dir.join("b_cmd.csv"), command(0.5e-3)).unwrap();
    let lag = "apply MODEL --effect sensor_lag --data a_cmd.csv -o lag.ron";
    let args: Vec<&str> = lag
        .split(' ')
        .map(|w| if w == "MODEL" { model } else { w })
        .collect();
    ok(&args, dir);
    let mut state: u64 = 7;
    for run in ["a", "b"] {
        let cmd = format!("{run}_cmd.csv");
        let truth = format!("{run}_truth.csv");
        ok(
            &[
                "run",
                "lag.ron",
                "--data",
                &cmd,
                "--set",
                "sensor_tau_s=0.01",
                "-o",
                &truth,
            ],
            dir,
        );
        let cmd = std::fs::read_to_string(dir.join(&cmd)).unwrap();
        let truth = std::fs::read_to_string(dir.join(&truth)).unwrap();
        let mut text = String::new();
        for (k, (c, t)) in cmd.lines().zip(truth.lines()).enumerate() {
            if k == 0 {
                text += &format!("{c},x\n");
                continue;
            }
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
            let u = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            let x: f64 = t.split(',').nth(1).unwrap().parse().unwrap();
            text += &format!("{c},{:e}\n", x + 4e-6 * u);
        }
        std::fs::write(dir.join(format!("{run}.csv")), text).unwrap();
    }
}

/// A folder with the lagged bench's measurements, and the reference model's path.
fn bench_dir() -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().unwrap();
    let model = common::root().join("models/ddv_actuator.ron");
    let model = model.to_str().unwrap().to_string();
    bench(dir.path(), &model);
    (dir, model)
}

#[test]
fn sharded_diagnosis_equals_the_local_one() {
    let (dir, model) = bench_dir();
    let (d, model) = (dir.path(), model.as_str());
    let base = [
        "diagnose",
        model,
        "--data",
        "a.csv",
        "b.csv",
        "--only",
        "sensor_lag,control_delay,stribeck_friction,laminar_orifice,piston_leakage",
    ];
    ok(&[&base[..], &["--json", "local.json"]].concat(), d);
    ok(&[&base[..], &["--plan", "plan.json"]].concat(), d);
    let local = std::fs::read_to_string(d.join("local.json")).unwrap();
    let verdict: serde_json::Value = serde_json::from_str(&local).unwrap();
    assert_eq!(verdict["verdict"], "sensor_lag", "{local}");

    for shards in [1, 2, 7] {
        let parts = run_shards("diagnose", "plan.json", shards, d);
        let merged = format!("diagnosis_{shards}.json");
        let mut args = vec!["diagnose", "merge", "plan.json"];
        args.extend(parts.iter().map(|s| s.as_str()));
        args.extend(["--json", merged.as_str()]);
        ok(&args, d);
        assert_eq!(
            std::fs::read_to_string(d.join(&merged)).unwrap(),
            local,
            "{shards} shards"
        );
    }

    // A Slurm array task screens its own shard.
    let task = Command::new(env!("CARGO_BIN_EXE_servoscope"))
        .args(["diagnose", "run", "plan.json", "-o", "task1.json"])
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env("SLURM_ARRAY_TASK_COUNT", "2")
        .current_dir(d)
        .output()
        .unwrap();
    assert!(task.status.success());
    assert_eq!(
        std::fs::read(d.join("task1.json")).unwrap(),
        std::fs::read(d.join("diagnose_part_2_1.json")).unwrap()
    );

    let merge = |parts: &[&str]| {
        let mut args = vec!["diagnose", "merge", "plan.json"];
        args.extend_from_slice(parts);
        args.extend(["--json", "bad.json"]);
        refused(&args, d)
    };
    let missing = merge(&["diagnose_part_2_0.json"]);
    assert!(missing.contains("are in no part"), "{missing}");
    let twice = merge(&[
        "diagnose_part_2_0.json",
        "diagnose_part_2_1.json",
        "diagnose_part_1_0.json",
    ]);
    assert!(
        twice.contains("is in both diagnose_part_2_0.json and diagnose_part_1_0.json"),
        "{twice}"
    );
    assert!(!d.join("bad.json").exists());

    // A part screened for another plan (another calibration) does not merge.
    ok(
        &[
            &base[..],
            &["--set", "beta=1.0e9", "--plan", "other_plan.json"],
        ]
        .concat(),
        d,
    );
    ok(
        &["diagnose", "run", "other_plan.json", "-o", "other.json"],
        d,
    );
    let other = merge(&["other.json"]);
    assert!(other.contains("screened for another plan"), "{other}");
}

/// The shards' parts of `plan` for `command` (diagnose or fit), run with `--shard`.
fn run_shards(command: &str, plan: &str, shards: usize, dir: &Path) -> Vec<String> {
    (0..shards)
        .map(|i| {
            let part = format!("{command}_part_{shards}_{i}.json");
            let shard = format!("{i}/{shards}");
            ok(&[command, "run", plan, "--shard", &shard, "-o", &part], dir);
            part
        })
        .collect()
}

#[test]
fn sharded_multistart_fit_equals_the_local_one() {
    let (dir, model) = bench_dir();
    let (d, model) = (dir.path(), model.as_str());
    let base = [
        "fit", model, "--data", "a.csv", "b.csv", "--params", "beta,M,B", "--seed", "2",
    ];
    let chi2 = |file: &str| -> f64 {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join(file)).unwrap()).unwrap();
        v["chi2_after"].as_f64().unwrap()
    };
    ok(&[&base[..], &["--json", "single.json"]].concat(), d);
    let many = ["--starts", "5"];
    ok(
        &[
            &base[..],
            &many,
            &["-o", "local.ron", "--json", "local.json"],
        ]
        .concat(),
        d,
    );
    assert!(chi2("local.json") <= chi2("single.json"));
    ok(
        &[&base[..], &many, &["--plan", "fit_plan.json"]].concat(),
        d,
    );
    for shards in [1, 2, 7] {
        let parts = run_shards("fit", "fit_plan.json", shards, d);
        let (ron, json) = (
            format!("merged_{shards}.ron"),
            format!("merged_{shards}.json"),
        );
        let mut args = vec!["fit", "merge", "fit_plan.json"];
        args.extend(parts.iter().map(|s| s.as_str()));
        args.extend(["-o", ron.as_str(), "--json", json.as_str()]);
        ok(&args, d);
        for (merged, local) in [(&json, "local.json"), (&ron, "local.ron")] {
            assert_eq!(
                std::fs::read_to_string(d.join(merged)).unwrap(),
                std::fs::read_to_string(d.join(local)).unwrap(),
                "{merged}"
            );
        }
    }
    let (ok_, _, err) = common::servoscope(
        &[
            "fit",
            "merge",
            "fit_plan.json",
            "fit_part_2_0.json",
            "-o",
            "bad.ron",
        ],
        d,
    );
    assert!(!ok_ && err.contains("are in no part"), "{err}");
    assert!(!d.join("bad.ron").exists());
}
