"""FMUs exported by `servoscope fmu`, checked by FMPy (a real FMI importer).

For each model and FMI version (3.0 and 2.0): `fmpy validate` finds nothing;
`fmpy.simulate_fmu` with a step and a sweep input matches `servoscope run` of the same
model and input; a parameter set through FMI changes the result as `--set` does.

Communication step: 1 ms. FMPy holds each input over a communication step, so
`servoscope run` is driven by the same staircase (each held value ends DELTA before the
next sample), and its output just before a sample is compared with the FMU's output at
that sample. Both runs use the solver tolerance RTOL, so that the two solutions (one
stopping at every communication point) agree far below the 1e-6 asked; the models are
copied with their absolute tolerance tightened to ATOL (relative to each state's typical
size) for the same reason.

Environment: SERVOSCOPE_BIN (default target/release/servoscope) with the runtime
library next to it.
"""

import csv
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("SERVOSCOPE_BIN", ROOT / "target" / "release" / "servoscope"))
STEP = 1e-3  # communication step (s)
RTOL = 1e-9  # solver tolerance of both runs
ATOL = 1e-8  # absolute tolerance of both runs (fraction of each state's typical size)
DELTA = 1e-9  # end of a held input before the next sample (s)
MATCH = 1e-6  # largest difference, relative to the channel's peak

MODELS = {
    "ddv_actuator": ROOT / "models" / "ddv_actuator.ron",
    "position_servo_hopsan": ROOT / "models" / "position_servo_hopsan.ron",
}


def servoscope(*args):
    done = subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """The models with the absolute tolerance ATOL."""
    out = tmp_path_factory.mktemp("models")
    copies = {}
    for name, model in MODELS.items():
        text = model.read_text()
        assert "atol: 1e-6" in text, name
        copies[name] = out / model.name
        copies[name].write_text(text.replace("atol: 1e-6", f"atol: {ATOL}"))
    return copies


@pytest.fixture(scope="module")
def fmus(models, tmp_path_factory):
    out = tmp_path_factory.mktemp("fmus")
    paths = {}
    for name, model in models.items():
        for fmi in ("3", "2"):
            path = out / f"{name}_fmi{fmi}.fmu"
            servoscope("fmu", model, "-o", path, "--fmi", fmi)
            paths[name, fmi] = path
    return paths


def grid(t_end):
    return np.round(np.arange(0.0, t_end + STEP / 2, STEP), 12)


def step_input(t):
    """1 mm position step at 0.1 s, then a 1 kN load step at 0.3 s."""
    return {"x_cmd": np.where(t >= 0.1, 1e-3, 0.0), "f_load": np.where(t >= 0.3, -1e3, 0.0)}


def sweep_input(t):
    """A 0.5 mm chirp from 1 to 20 Hz over the run, no load."""
    f0, f1, T = 1.0, 20.0, t[-1]
    phase = 2 * np.pi * (f0 * t + (f1 - f0) * t**2 / (2 * T))
    return {"x_cmd": 5e-4 * np.sin(phase), "f_load": np.zeros_like(t)}


def run_servoscope(model, t, inputs, tmp, sets=()):
    """`servoscope run` on the staircase of `inputs` (sampled at t); outputs at t[0] and
    just before each later sample."""
    set_args = [a for s in sets for a in ("--set", s)]
    out = tmp / "run.csv"
    if inputs is None:
        servoscope("run", model, "--t-end", t[-1], "--rtol", RTOL, "-o", out, *set_args)
        return read_csv(out)
    rows_t = np.empty(2 * len(t) - 1)
    rows_t[0::2] = t
    rows_t[1::2] = t[1:] - DELTA
    data = tmp / "input.csv"
    with open(data, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", *inputs])
        for i, ti in enumerate(rows_t):
            k = i // 2
            w.writerow([repr(float(ti))] + [repr(float(v[k])) for v in inputs.values()])
    servoscope("run", model, "--data", data, "--rtol", RTOL, "-o", out, *set_args)
    table = read_csv(out)
    # Row 0 is t[0]; row 2k-1 is just before sample k.
    return {name: np.concatenate([col[:1], col[1::2]]) for name, col in table.items()}


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    header, values = rows[0], np.array(rows[1:], dtype=float)
    return {name: values[:, i] for i, name in enumerate(header)}


def run_fmu(path, t, inputs, start_values=None):
    signals = None
    if inputs is not None:
        dtype = [("time", np.float64)] + [(n, np.float64) for n in inputs]
        signals = np.array(list(zip(t, *inputs.values())), dtype=dtype)
    return simulate_fmu(
        str(path),
        start_time=0.0,
        stop_time=float(t[-1]),
        output_interval=STEP,
        relative_tolerance=RTOL,
        input=signals,
        start_values=start_values or {},
    )


def assert_match(fmu, run, outputs):
    assert len(fmu) == len(run["t"]), (len(fmu), len(run["t"]))
    for name in outputs:
        peak = np.max(np.abs(run[name]))
        err = np.max(np.abs(fmu[name] - run[name])) / peak if peak > 0 else 0.0
        assert err <= MATCH, f"{name}: relative difference {err:.2e}"


def outputs_of(fmu_result):
    return [n for n in fmu_result.dtype.names if n != "time"]


@pytest.mark.parametrize("fmi", ["3", "2"])
@pytest.mark.parametrize("name", list(MODELS))
def test_fmpy_validate_finds_nothing(fmus, name, fmi):
    assert validate_fmu(str(fmus[name, fmi])) == []


@pytest.mark.parametrize("fmi", ["3", "2"])
@pytest.mark.parametrize("signal", [step_input, sweep_input])
def test_ddv_driven_by_fmpy_matches_run(models, fmus, tmp_path, fmi, signal):
    t = grid(0.5)
    inputs = signal(t)
    fmu = run_fmu(fmus["ddv_actuator", fmi], t, inputs)
    run = run_servoscope(models["ddv_actuator"], t, inputs, tmp_path)
    assert_match(fmu, run, outputs_of(fmu))


@pytest.mark.parametrize("fmi", ["3", "2"])
def test_hopsan_servo_matches_run(models, fmus, tmp_path, fmi):
    t = grid(1.5)  # the model's reference steps at 1 s; the relief valve opens at 1.09 s
    fmu = run_fmu(fmus["position_servo_hopsan", fmi], t, None)
    run = run_servoscope(models["position_servo_hopsan"], t, None, tmp_path)
    assert_match(fmu, run, outputs_of(fmu))


@pytest.mark.parametrize("fmi", ["3", "2"])
def test_parameter_set_through_fmi_acts_like_set(models, fmus, tmp_path, fmi):
    t = grid(0.3)
    inputs = step_input(t)
    path = fmus["ddv_actuator", fmi]
    base = run_fmu(path, t, inputs)
    stiff = run_fmu(path, t, inputs, start_values={"beta": 1.6e9})
    run = run_servoscope(models["ddv_actuator"], t, inputs, tmp_path, sets=["beta=1.6e9"])
    assert_match(stiff, run, outputs_of(stiff))
    # The parameter matters: the pressures move by far more than the match tolerance.
    assert np.max(np.abs(stiff["pa"] - base["pa"])) > 1e2 * MATCH * np.max(np.abs(base["pa"]))
