"""The rest of the API: parameters, ports, check, experiments and suites, compare,
save, report, the effect catalog and progress bars."""

import numpy as np
import pandas as pd
import pytest

import servoscope
from conftest import DDV, sweep_input, write_csv


def test_parameters_read_and_set_with_expressions(tmp_path):
    model = servoscope.load(DDV)
    beta = model.parameters["beta"]
    assert (beta.value, beta.unit, beta.bounds, beta.si) == (1.2e9, "Pa", (0.72e9, 1.68e9), 1.2e9)
    assert beta.doc == "effective bulk modulus"
    assert model.parameters["wn"].value == "2*pi*25"
    assert model.parameters["wn"].si == pytest.approx(2 * np.pi * 25)
    model.parameters["Ps"] = "900 psi"
    model.parameters.set(beta=1.0e9, M="25")
    assert model.parameters["Ps"].si == pytest.approx(900 * 6894.757293168361)
    assert model.parameters["beta"].si == 1.0e9
    assert model.parameters["M"].si == 25.0
    assert "beta" in model.parameters and len(model.parameters) == len(model.parameters.to_dataframe())
    copy = model.with_parameters(beta=1.1e9)
    assert copy.parameters["beta"].si == 1.1e9 and model.parameters["beta"].si == 1.0e9


def test_ports_and_check():
    model = servoscope.load(DDV)
    assert model.inports["x_cmd"] == ("position", "m", 0.0)
    assert list(model.outports) == ["x", "xv", "pa", "pb", "u"]
    assert model.outports["pa"].unit == "Pa"
    assert model.check() == {"blocks": 8, "states": 7}


def test_experiments_from_frames_arrays_files_and_suites(tmp_path):
    t, cols = sweep_input(length=1.0)
    frame = pd.DataFrame({"time": t, **cols})
    from_frame = servoscope.Experiment(frame, name="a", params={"M": 22.0})
    assert from_frame.name == "a" and from_frame.params == {"M": 22.0}
    assert np.array_equal(from_frame.time, t)
    assert list(from_frame.to_dataframe().columns) == ["x_cmd", "f_load"]
    write_csv(tmp_path / "b.csv", t, cols)
    (tmp_path / "suite.ron").write_text(
        '(experiments: [(file: "b.csv", params: {"M": 21.0}), (name: "c", file: "b.csv", maps: ["f_load=x_cmd"])])'
    )
    suite = servoscope.Suite.read(tmp_path / "suite.ron")
    assert [e.name for e in suite] == ["b", "c"]
    assert suite[0].params == {"M": 21.0}
    assert np.array_equal(suite[1].to_dataframe()["f_load"], cols["x_cmd"])
    frames = servoscope.Suite.from_dataframes({"x": frame, "y": frame}, params={"y": {"M": 24.0}})
    assert [e.name for e in frames] == ["x", "y"] and frames[1].params == {"M": 24.0}
    model = servoscope.load(DDV)
    # an experiment's own parameter values reach the run
    assert not model.run(frames[0], progress=False).equals(model.run(frames[1], progress=False))


def test_compare_gives_a_table_per_experiment_and_channel_and_regions(cli, tmp_path):
    model = servoscope.load(DDV)
    rig = servoscope.demo_rig(["step_small"])
    cmp = model.compare(rig)
    assert list(cmp.table.index.names) == ["experiment", "channel"]
    assert {"nrmse", "max_error", "chi2_per_n"} <= set(cmp.table.columns)
    assert cmp.table.loc[("step_small", "x"), "nrmse"] > 0
    assert cmp.error == pytest.approx(cmp.table["nrmse"].mean())
    assert len(cmp.regions) > 0 and "text" in cmp.regions


def test_save_is_atomic_and_never_over_its_source(tmp_path):
    source = tmp_path / "m.ron"
    source.write_text(DDV.read_text())
    model = servoscope.load(source)
    model.parameters["beta"] = 1.0e9
    with pytest.raises(servoscope.UsageError, match="refusing to overwrite the input model"):
        model.save(source)
    assert source.read_text() == DDV.read_text()
    model.save(tmp_path / "other.ron")
    assert servoscope.load(tmp_path / "other.ron").parameters["beta"].si == 1.0e9
    model.save(source, overwrite=True)
    assert servoscope.load(source).parameters["beta"].si == 1.0e9
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.ron", "other.ron"]


def test_report_writes_the_html_report(tmp_path):
    index = servoscope.load(DDV).report(servoscope.demo_rig(["step_small"]), tmp_path / "report")
    assert index.endswith("index.html")
    assert "<html" in open(index).read().lower()


def test_effects_catalog():
    catalog = servoscope.effects()
    assert "stribeck_friction" in catalog.index
    assert catalog.loc["sensor_lag", "attaches_to"] == ["sensor"]


def test_run_shows_a_tqdm_bar_by_default(capsys):
    servoscope.load(DDV).run(t_end=0.2)
    assert "simulating" in capsys.readouterr().err
