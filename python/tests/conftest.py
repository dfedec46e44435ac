"""Shared fixtures: the repository, the CLI binary the package is checked against, and
CSV files written so that the CLI reads exactly the values Python holds."""

import os
import pathlib
import subprocess

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
DDV = REPO / "models" / "ddv_actuator.ron"


def cli_path() -> pathlib.Path:
    """The release CLI: $SERVOSCOPE_BIN, else the one under the cargo target directory."""
    if "SERVOSCOPE_BIN" in os.environ:
        return pathlib.Path(os.environ["SERVOSCOPE_BIN"])
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return target / "release" / "servoscope"


@pytest.fixture(scope="session")
def cli():
    """Runs the CLI with arguments; returns the completed process (never raises)."""
    binary = cli_path()
    assert binary.exists(), f"{binary}: build it with cargo build --release -p servoscope"

    def run(*args, cwd=None):
        return subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True, cwd=cwd)

    return run


def write_csv(path, time, columns: dict) -> pathlib.Path:
    """Writes time and columns with 17 significant digits: the CLI parses back the same
    doubles."""
    table = np.column_stack([time, *columns.values()])
    np.savetxt(path, table, delimiter=",", header=",".join(["t", *columns]), comments="", fmt="%.17g")
    return pathlib.Path(path)


def read_csv(path):
    """The CLI's output CSV as (header, array)."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def sweep_input(amplitude=5e-3, length=8.0):
    """The reference sweep's command: a log chirp 0.5 -> 40 Hz over 8 s at 1 kHz."""
    t = np.arange(int(round(length * 1000)) + 1) * 1e-3
    f0, f1 = 0.5, 40.0
    phase = 2 * np.pi * f0 * length / np.log(f1 / f0) * ((f1 / f0) ** (t / length) - 1)
    return t, {"x_cmd": amplitude * np.sin(phase), "f_load": np.zeros_like(t)}
