"""Bad input raises the typed exception with the CLI's one-line message, for every case
of tests/bad_inputs/expected.txt a Python call can make."""

import pytest

import servoscope
from conftest import DDV, REPO

BAD = REPO / "tests" / "bad_inputs"


def cases():
    for line in (BAD / "expected.txt").read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        file, command, message = (part.strip() for part in line.split("|", 2))
        if file.endswith(".fmu"):
            continue  # FMU archives are checked by `servoscope check`, not loaded as models
        yield pytest.param(file, command, message, id=file)


def call(file, command):
    path = BAD / file
    if command == "check":
        servoscope.load(path).check()
    elif command == "run":
        servoscope.load(path).run(progress=False)
    elif command == "data":
        servoscope.load(DDV).run(path, progress=False)
    elif command == "map":
        servoscope.load(DDV).run(servoscope.Experiment.from_csv(path, ["x_cmd=nope"]), progress=False)


def cli_args(file, command):
    path = BAD / file
    return {
        "check": ["check", path],
        "run": ["run", path, "-o", "/dev/null"],
        "data": ["run", DDV, "--data", path, "-o", "/dev/null"],
        "map": ["run", DDV, "--data", path, "--map", "x_cmd=nope", "-o", "/dev/null"],
    }[command]


EXPECTED_TYPE = {
    "check": servoscope.ModelError,
    "data": servoscope.DataError,
    "map": servoscope.DataError,
}


@pytest.mark.parametrize("file, command, message", list(cases()))
def test_bad_input_raises_the_cli_message(cli, file, command, message):
    with pytest.raises(servoscope.ServoscopeError) as raised:
        call(file, command)
    assert message in str(raised.value)
    if command in EXPECTED_TYPE:
        assert isinstance(raised.value, EXPECTED_TYPE[command]), type(raised.value)
    done = cli(*cli_args(file, command))
    assert done.returncode == 1
    assert done.stderr.strip().splitlines()[-1] == f"servoscope: error: {raised.value}"


def test_failing_simulations_raise_simulation_error():
    with pytest.raises(servoscope.SimulationError, match="the solver's step fell to"):
        servoscope.load(BAD / "solver_fails.ron").run(progress=False)


def test_unknown_parameters_and_effects_are_usage_errors():
    model = servoscope.load(DDV)
    with pytest.raises(servoscope.UsageError, match="no model parameter 'nope'"):
        model.parameters["nope"] = 1.0
    with pytest.raises(servoscope.UsageError, match="did you mean 'sensor_lag'"):
        model.diagnose([], only=["sensor_lgs"])


def test_arrays_are_checked_like_csv_files():
    model = servoscope.load(DDV)
    with pytest.raises(servoscope.DataError, match="is not after the previous"):
        model.run({"t": [0.0, 0.1, 0.1], "x_cmd": [0.0, 1.0, 2.0]})
    with pytest.raises(servoscope.DataError, match="not finite"):
        model.run({"t": [0.0, 0.1], "x_cmd": [0.0, float("nan")]})
    with pytest.raises(servoscope.DataError, match="no column drives an inport"):
        model.run({"t": [0.0, 0.1], "command": [0.0, 1.0]})
