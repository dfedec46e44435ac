"""`fit` and `diagnose` on a small synthetic case (the demo rig's measurements, two
experiments, two parameters, two effects) give what the CLI gives on the same files."""

import json

import numpy as np
import pytest

import servoscope
from conftest import DDV, write_csv

EXPERIMENTS = ["step_small", "sine_low"]
PARAMS = ["beta", "B"]
EFFECTS = ["stribeck_friction", "sensor_lag"]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("rig")
    paths = []
    for e in servoscope.demo_rig(EXPERIMENTS):
        df = e.to_dataframe()
        paths.append(write_csv(folder / f"{e.name}.csv", df.index.to_numpy(), {c: df[c].to_numpy() for c in df.columns}))
    return paths


@pytest.fixture(scope="module")
def suite(files):
    return servoscope.Suite(servoscope.Experiment.from_csv(p) for p in files)


def test_fit_gives_the_cli_parameters(cli, files, suite, tmp_path):
    out = tmp_path / "fit.json"
    fitted_ron = tmp_path / "fitted.ron"
    done = cli("fit", DDV, "--data", *files, "--params", ",".join(PARAMS), "--json", out, "-o", fitted_ron)
    assert done.returncode == 0, done.stderr
    expected = json.loads(out.read_text())
    model = servoscope.load(DDV)
    fitted, result = model.fit(suite, params=PARAMS, progress=False)
    assert list(result.estimates.index) == PARAMS
    assert result.estimates["value"].tolist() == expected["values"]
    assert result.estimates["std"].tolist() == expected["std"]
    assert result.correlations.to_numpy().tolist() == expected["correlation"]
    assert result.chi2_after < result.chi2_before
    assert fitted.to_ron() == fitted_ron.read_text()
    assert fitted.parameters["beta"].si == expected["values"][0]


def test_a_multistart_fit_gives_the_cli_parameters(cli, files, suite, tmp_path):
    out = tmp_path / "fit.json"
    args = ("--params", ",".join(PARAMS), "--starts", "3", "--seed", "5", "--json", out)
    done = cli("fit", DDV, "--data", *files, *args)
    assert done.returncode == 0, done.stderr
    expected = json.loads(out.read_text())
    _, single = servoscope.load(DDV).fit(suite, params=PARAMS, progress=False)
    _, result = servoscope.load(DDV).fit(suite, params=PARAMS, progress=False, starts=3, seed=5)
    assert result.estimates["value"].tolist() == expected["values"]
    assert result.chi2_after <= single.chi2_after


def test_diagnose_gives_the_cli_verdict(cli, files, suite, tmp_path):
    out = tmp_path / "diag.json"
    only = [arg for e in EFFECTS for arg in ("--only", e)]
    done = cli("diagnose", DDV, "--data", *files, *only, "--json", out)
    assert done.returncode == 0, done.stderr
    expected = json.loads(out.read_text())
    lines = []
    d = servoscope.load(DDV).diagnose(suite, only=EFFECTS, progress=lines.append)
    assert lines, "status lines reach the callback"
    assert d.verdict == expected["verdict"] == "stribeck_friction"
    assert d.block == "piston"
    assert d.calibrated["value"].to_dict() == expected["calibrated"]["params"]
    assert d.candidates["effect"].tolist() == [c["effect"] for c in expected["candidates"]]
    assert d.candidates["bic_gain"].tolist() == [c["bic_gain"] for c in expected["candidates"]]
    assert d.unexplained.index.tolist() == [u["channel"] for u in expected["unexplained"]]
    assert (d.unexplained["chi2_per_n"] > 4).all()
    labels = [label for label, _ in d.ladder]
    assert labels == ["baseline", "calibrated", "+stribeck_friction on piston"]
    improved = d.apply()
    assert "piston_Fc" in improved.parameters
    after = improved.compare(suite)
    assert after.error < d.baseline_error
    assert np.isclose(100 * after.error, d.ladder[-1][1])
    index = d.report(tmp_path / "report")
    assert index.endswith("index.html")
