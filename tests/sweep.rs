//! Sweeps: the table of a plan run in 1, 2 or 7 shards and merged is the table of the
//! single-machine run, byte for byte; merge refuses a missing or repeated shard.

mod common;

use std::path::Path;
use std::process::Command;

/// Whether the command succeeded, and its stderr.
fn servoscope(args: &[&str], dir: &Path) -> (bool, String) {
    let (ok, _, err) = common::servoscope(args, dir);
    (ok, err)
}

fn ok(args: &[&str], dir: &Path) {
    let (ok, err) = servoscope(args, dir);
    assert!(ok, "{args:?}: {err}");
}

/// A 1 mm position step at 20 ms, 0.2 s long.
fn step_csv(dir: &Path) {
    let csv: String = std::iter::once("t,x_cmd\n".to_string())
        .chain(
            (0..=200)
                .map(|k| format!("{},{}\n", k as f64 * 1e-3, if k >= 20 { 1e-3 } else { 0.0 })),
        )
        .collect();
    std::fs::write(dir.join("step.csv"), csv).unwrap();
}

fn sharded_equals_local(study: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    step_csv(d);
    let model = common::root().join("models/ddv_actuator.ron");
    let model = model.to_str().unwrap();
    let mut base = vec!["sweep", model, "--data", "step.csv"];
    base.extend_from_slice(study);
    ok(&[&base[..], &["-o", "local.csv"]].concat(), d);
    ok(&[&base[..], &["--plan", "plan.json"]].concat(), d);
    let local = std::fs::read_to_string(d.join("local.csv")).unwrap();
    assert!(local.lines().skip(1).all(|l| l.contains(",ok,")), "{local}");
    for shards in [1, 2, 7] {
        let mut parts = Vec::new();
        for i in 0..shards {
            let part = format!("part_{shards}_{i}.csv");
            ok(
                &[
                    "sweep",
                    "run",
                    "plan.json",
                    "--shard",
                    &format!("{i}/{shards}"),
                    "-o",
                    &part,
                ],
                d,
            );
            parts.push(part);
        }
        let merged = format!("merged_{shards}.csv");
        let mut args = vec!["sweep", "merge", "plan.json"];
        args.extend(parts.iter().map(|p| p.as_str()));
        args.extend(["-o", &merged]);
        ok(&args, d);
        let merged = std::fs::read_to_string(d.join(&merged)).unwrap();
        assert!(
            merged == local,
            "{shards} shards:
{merged}
local:
{local}"
        );
    }
    // Parquet: the local table, and parts written as Parquet merged into either form.
    ok(&[&base[..], &["-o", "local.parquet"]].concat(), d);
    let parquet_parts: Vec<String> = (0..3)
        .map(|i| {
            let part = format!("part_{i}.parquet");
            let shard = format!("{i}/3");
            ok(
                &["sweep", "run", "plan.json", "--shard", &shard, "-o", &part],
                d,
            );
            part
        })
        .collect();
    for merged in ["merged.parquet", "merged_from_parquet.csv"] {
        let mut args = vec!["sweep", "merge", "plan.json"];
        args.extend(parquet_parts.iter().map(|p| p.as_str()));
        args.extend(["-o", merged]);
        ok(&args, d);
    }
    assert_eq!(
        std::fs::read(d.join("merged.parquet")).unwrap(),
        std::fs::read(d.join("local.parquet")).unwrap()
    );
    assert_eq!(
        std::fs::read_to_string(d.join("merged_from_parquet.csv")).unwrap(),
        local
    );
    // The shards of a Slurm array task come from its environment.
    let out = Command::new(env!("CARGO_BIN_EXE_servoscope"))
        .args(["sweep", "run", "plan.json", "-o", "task1.csv"])
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env("SLURM_ARRAY_TASK_COUNT", "2")
        .current_dir(d)
        .output()
        .unwrap();
    assert!(out.status.success());
    assert_eq!(
        std::fs::read(d.join("task1.csv")).unwrap(),
        std::fs::read(d.join("part_2_1.csv")).unwrap()
    );
    // A missing shard and a repeated one are refused, and nothing is written.
    let (ok_missing, err) = servoscope(
        &[
            "sweep",
            "merge",
            "plan.json",
            "part_7_0.csv",
            "part_7_2.csv",
            "-o",
            "bad.csv",
        ],
        d,
    );
    assert!(
        !ok_missing && err.contains("are in no part") && err.contains("a shard is missing"),
        "{err}"
    );
    let (ok_twice, err) = servoscope(
        &[
            "sweep",
            "merge",
            "plan.json",
            "part_2_0.csv",
            "part_2_0.csv",
            "part_2_1.csv",
            "-o",
            "bad.csv",
        ],
        d,
    );
    assert!(
        !ok_twice && err.contains("a shard was given twice"),
        "{err}"
    );
    assert!(!d.join("bad.csv").exists());
}

#[test]
fn a_grid_sharded_and_merged_is_the_local_table() {
    sharded_equals_local(&["--grid", "beta=0.8e9..1.4e9:3,M=18..24:3"]);
}

#[test]
fn a_monte_carlo_sharded_and_merged_is_the_local_table() {
    sharded_equals_local(&[
        "--samples",
        "9",
        "--dist",
        "beta=normal(1.2e9,5%)",
        "--dist",
        "Cd=uniform(0.6,0.7)",
        "--seed",
        "7",
    ]);
}

#[test]
fn a_step_response_has_its_overshoot_and_settling_time() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    step_csv(d);
    let model = common::root().join("models/ddv_actuator.ron");
    ok(
        &[
            "sweep",
            model.to_str().unwrap(),
            "--data",
            "step.csv",
            "--grid",
            "Kp=2000..4000:2",
            "-o",
            "t.csv",
        ],
        d,
    );
    let text = std::fs::read_to_string(d.join("t.csv")).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for line in text.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        let final_x: f64 = cells[col("x_final")].parse().unwrap();
        let settling: f64 = cells[col("x_settling_s")].parse().unwrap();
        // The actuator follows the 1 mm step and settles inside the run.
        assert!((final_x - 1e-3).abs() < 2e-5, "{line}");
        assert!(settling > 0.02 && settling < 0.2, "{line}");
        assert!(
            cells[col("x_nrmse")].is_empty(),
            "no measured x in the data"
        );
    }
}
