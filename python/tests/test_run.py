"""`Model.run` equals `servoscope run` bit for bit, whatever form the input takes."""

import numpy as np
import pandas as pd

import servoscope
from conftest import DDV, read_csv, sweep_input, write_csv


def assert_same_as_cli(df, out_csv):
    header, table = read_csv(out_csv)
    assert header[1:] == list(df.columns)
    assert np.array_equal(df.index.to_numpy(), table[:, 0])
    for k, name in enumerate(df.columns, start=1):
        assert np.array_equal(df[name].to_numpy(), table[:, k]), name


def test_run_on_the_sweep_equals_the_cli(cli, tmp_path):
    t, cols = sweep_input()
    data = write_csv(tmp_path / "sweep.csv", t, cols)
    out = tmp_path / "cli.csv"
    assert cli("run", DDV, "--data", data, "-o", out).returncode == 0
    model = servoscope.load(DDV)
    from_arrays = model.run({"t": t, **cols}, progress=False)
    assert_same_as_cli(from_arrays, out)
    assert from_arrays.index.name == "t"
    assert from_arrays.attrs["units"] == {"x": "m", "xv": "m", "pa": "Pa", "pb": "Pa", "u": "V"}
    frame = pd.DataFrame(cols, index=pd.Index(t, name="t"))
    assert from_arrays.equals(model.run(frame, progress=False))
    assert from_arrays.equals(model.run(data, progress=False))


def test_run_without_data_and_with_settings_equals_the_cli(cli, tmp_path):
    out = tmp_path / "cli.csv"
    args = ["--t-end", "0.5", "--solver", "rk4", "--dt", "1e-5", "--set", "beta=1.0e9", "--set", "Ps=900 psi"]
    assert cli("run", DDV, *args, "-o", out).returncode == 0
    model = servoscope.load(DDV)
    df = model.run(t_end=0.5, solver="rk4", dt=1e-5, set={"beta": 1.0e9, "Ps": "900 psi"}, progress=False)
    assert_same_as_cli(df, out)


def test_a_progress_callback_sees_the_run_advance():
    seen = []
    servoscope.load(DDV).run(t_end=0.2, progress=seen.append)
    assert seen and seen == sorted(seen) and seen[-1] <= 1.0


PASSTHROUGH = """(
    name: "passthrough",
    inports: [(name: "u", quantity: signal)],
    outports: [(name: "y", from: "g.y")],
    blocks: {"g": (kind: "gain", params: {"k": 2.0})},
    wires: [(from: "u", to: ["g.u"])],
    simulation: (solver: "rk4", dt: 1e-3, t_end: 1.0),
)"""


def test_a_million_samples_pass_as_arrays():
    model = servoscope.loads(PASSTHROUGH, "passthrough.ron")
    n = 1_000_000
    t = np.arange(n) * 1e-6
    u = np.sin(2 * np.pi * 3 * t)
    df = model.run({"t": t, "u": u}, progress=False)
    assert len(df) == n
    assert np.array_equal(df.index.to_numpy(), t)
    np.testing.assert_allclose(df["y"].to_numpy(), 2 * u, rtol=0, atol=1e-12)


def test_a_million_samples_convert_without_a_python_loop():
    import time

    n = 1_000_000
    t = np.arange(n) * 1e-6
    start = time.perf_counter()
    exp = servoscope.Experiment({"t": t, "u": np.cos(t), "v": np.sin(t)}, name="big")
    elapsed = time.perf_counter() - start
    assert np.array_equal(exp.time, t)
    # a Python loop over 3e6 values takes seconds; copying arrays takes milliseconds
    assert elapsed < 0.5, f"{elapsed:.3f} s to take {n} samples"
