"""Time of one doStep series: the reference actuator's FMU run from FMPy against
`servoscope run` of the same model and input (1.1 s sweep sampled every 1 ms, the
model's own tolerance), best of five each: FMPy's defaults (unzip and validate on every
call), then the doStep series alone (the FMU extracted once, no validation), with and
without the input. FMPy's own cost per step is measured on the stateless controller
(tests/fmu/ddv_controller.ron, two inputs as the actuator has) stepped the same way: what
remains above it is the FMU's work. Prints the figures BENCHMARKS.md records.

    SERVOSCOPE_BIN=target/release/servoscope python tests/fmu/bench_fmpy.py
"""

import csv
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import extract, simulate_fmu
from test_fmpy import BIN, MODELS, STEP, grid, sweep_input

CONTROLLER = Path(__file__).resolve().parent / "ddv_controller.ron"

REPEATS = 5


def best(f):
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return min(times)


def main():
    tmp = Path(tempfile.mkdtemp())
    model = MODELS["ddv_actuator"]
    t = grid(1.1)
    inputs = sweep_input(t)
    data = tmp / "sweep.csv"
    with open(data, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", *inputs])
        for k, tk in enumerate(t):
            w.writerow([repr(float(tk))] + [repr(float(v[k])) for v in inputs.values()])
    signals = np.array(
        list(zip(t, *inputs.values())),
        dtype=[("time", np.float64)] + [(n, np.float64) for n in inputs],
    )
    print(f"steps: {len(t) - 1} doStep calls of {STEP} s")
    x_cmd = inputs["x_cmd"]
    loop_signals = np.array(
        list(zip(t, x_cmd, 0.9 * x_cmd)),
        dtype=[("time", np.float64), ("r", np.float64), ("y", np.float64)],
    )
    for fmi in ("3", "2"):
        fmu = tmp / f"ddv_fmi{fmi}.fmu"
        subprocess.run([BIN, "fmu", model, "-o", fmu, "--fmi", fmi], check=True, capture_output=True)
        run = best(lambda: subprocess.run(
            [BIN, "run", model, "--data", data, "-o", tmp / "run.csv"], check=True))
        fmpy = best(lambda: simulate_fmu(
            str(fmu), stop_time=float(t[-1]), output_interval=STEP, input=signals))
        unzipped = extract(str(fmu))
        series = best(lambda: simulate_fmu(
            unzipped, validate=False, stop_time=float(t[-1]), output_interval=STEP,
            input=signals))
        held = best(lambda: simulate_fmu(
            unzipped, validate=False, stop_time=float(t[-1]), output_interval=STEP))
        controller = tmp / f"controller_fmi{fmi}.fmu"
        subprocess.run([BIN, "fmu", CONTROLLER, "-o", controller, "--fmi", fmi], check=True,
                       capture_output=True)
        controller_unzipped = extract(str(controller))
        floor = best(lambda: simulate_fmu(
            controller_unzipped, validate=False, stop_time=float(t[-1]),
            output_interval=STEP, input=loop_signals))
        print(f"FMI {fmi}: servoscope run {run * 1e3:.1f} ms; FMPy defaults "
              f"{fmpy * 1e3:.1f} ms ({fmpy / run:.2f}x); doStep series "
              f"{series * 1e3:.1f} ms ({series / run:.2f}x); without input "
              f"{held * 1e3:.1f} ms ({held / run:.2f}x); FMPy's loop alone (stateless "
              f"controller, same input) {floor * 1e3:.1f} ms ({floor / run:.2f}x); the "
              f"series less that {(series - floor) * 1e3:.1f} ms "
              f"({(series - floor) / run:.2f}x)")


if __name__ == "__main__":
    main()
