"""`Model`: a loaded model, its parameters and ports, and what the library does with it
(run, compare, fit, diagnose, save, report), with pandas results."""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Iterable, NamedTuple, Optional

import numpy as np
import pandas as pd

from . import _native
from .data import Experiment, natives
from .progress import fraction_progress, status_progress


def load(path) -> "Model":
    """Loads a model file (RON)."""
    return Model(_native.load(os.fspath(path)))


def loads(text: str, name: str = "model.ron") -> "Model":
    """A model from RON text; `name` stands for the file in messages."""
    return Model(_native.Model.from_text(text, name))


class Parameter(NamedTuple):
    """A model parameter: its value as written (a number in `unit`, or an expression),
    unit, bounds (in `unit`; None if it is not uncertain), doc and the value in SI."""

    value: object
    unit: str
    bounds: Optional[tuple]
    doc: str
    si: Optional[float]


class Port(NamedTuple):
    """A root inport or outport: quantity, SI unit and (inports) the default value."""

    quantity: str
    unit: str
    default: Optional[float] = None


class Parameters(Mapping):
    """The model's parameters by name. Assigning a value (SI number, or an expression
    with a unit like ``"1000 psi"``) sets it in the model; ``set(a=1, b="2 bar")`` sets
    several."""

    def __init__(self, model: "Model"):
        self._model = model

    def _table(self) -> dict:
        return {
            p["name"]: Parameter(p["value"], p["unit"], p["bounds"], p["doc"], p["si"])
            for p in self._model._native.parameters()
        }

    def __getitem__(self, name: str) -> Parameter:
        return self._table()[name]

    def __iter__(self):
        return iter(self._table())

    def __len__(self) -> int:
        return len(self._table())

    def __setitem__(self, name: str, value) -> None:
        self.set({name: value})

    def set(self, values: Optional[Mapping] = None, **more) -> None:
        """Sets parameters (SI numbers or expressions with units) in the model."""
        values = {**(values or {}), **more}
        self._model._native = self._model._native.with_parameters(values)

    def to_dataframe(self) -> pd.DataFrame:
        """The parameters as a table indexed by name."""
        table = self._table()
        return pd.DataFrame(list(table.values()), index=pd.Index(list(table), name="name"))

    def __repr__(self) -> str:
        return repr(self.to_dataframe())


def _options(solver, dt, rtol, set) -> dict:
    return {"solver": solver, "dt": dt, "rtol": rtol, "set": dict(set) if set else None}


def _comparison_table(cmp: dict) -> pd.DataFrame:
    rows = []
    for e in cmp["experiments"]:
        for c in e["channels"]:
            n = max(c["n"], 1)
            rows.append(
                {
                    "experiment": e["name"],
                    "channel": c["channel"],
                    "nrmse": c["nrmse"],
                    "max_error": c["max_error"],
                    "chi2_per_n": c["chi2"] / n,
                    "rms": c["rms"],
                    "correlation": c["correlation"],
                    "noise": c["noise"],
                    "n": c["n"],
                }
            )
    return pd.DataFrame(rows).set_index(["experiment", "channel"])


@dataclass
class Comparison:
    """A model against measurements: ``table`` per experiment and channel (NRMSE as a
    fraction, max error and RMS in SI, chi2/N), the failure ``regions`` (one row each,
    with a plain sentence in ``text``), the overall mean NRMSE ``error`` and chi2/N."""

    table: pd.DataFrame
    regions: pd.DataFrame
    error: float
    chi2_per_n: float

    @classmethod
    def from_json(cls, cmp_text: str, regions_text: str = "[]") -> "Comparison":
        cmp = json.loads(cmp_text)
        regions = pd.DataFrame(json.loads(regions_text))
        return cls(_comparison_table(cmp), regions, cmp["error"], cmp["chi2"] / max(cmp["n"], 1))


@dataclass
class FitResult:
    """A calibration: ``estimates`` (initial, value and 1-sigma per parameter, SI),
    ``correlations`` of the estimates, the strongly ``correlated`` pairs, chi2/N before
    and after, the work done, and the comparisons ``before`` and ``after``."""

    estimates: pd.DataFrame
    correlations: pd.DataFrame
    correlated: list
    chi2_before: float
    chi2_after: float
    iterations: int
    simulations: int
    before: Comparison
    after: Optional[Comparison]

    @property
    def values(self) -> dict:
        """The fitted values by parameter (SI)."""
        return self.estimates["value"].to_dict()

    @property
    def uncertainties(self) -> dict:
        """The 1-sigma uncertainty of each fitted value (SI)."""
        return self.estimates["std"].to_dict()


def _fit_result(fit_text: str, before_text: str, after_text: str, correlated) -> FitResult:
    fit = json.loads(fit_text)
    names = [p["name"] for p in fit["params"]]
    estimates = pd.DataFrame(
        {"initial": fit["initial"], "value": fit["values"], "std": fit["std"]},
        index=pd.Index(names, name="parameter"),
    )
    correlations = pd.DataFrame(fit["correlation"], index=names, columns=names)
    n = max(fit["n_residuals"], 1)
    after = json.loads(after_text)
    return FitResult(
        estimates=estimates,
        correlations=correlations,
        correlated=list(correlated),
        chi2_before=fit["chi2_before"] / n,
        chi2_after=fit["chi2_after"] / n,
        iterations=fit["iterations"],
        simulations=fit["simulations"],
        before=Comparison.from_json(before_text),
        after=None if after is None else Comparison.from_json(after_text),
    )


class Model:
    """A block-diagram model. Build one with `servoscope.load(path)`."""

    def __init__(self, native: "_native.Model"):
        self._native = native

    @property
    def path(self) -> Optional[str]:
        """The file the model was loaded from, if any."""
        path = self._native.path
        return None if path is None else os.fspath(path)

    @property
    def name(self) -> str:
        """The model's name."""
        return self._native.name

    @property
    def parameters(self) -> Parameters:
        """The parameters: value, unit, bounds, doc and SI value by name; assignable."""
        return Parameters(self)

    @property
    def inports(self) -> dict:
        """The root inports by name: quantity, SI unit, default value."""
        return {n: Port(q, u, d) for n, q, u, d in self._native.inports()}

    @property
    def outports(self) -> dict:
        """The root outports by name: quantity and SI unit."""
        return {n: Port(q, u) for n, q, u in self._native.outports()}

    def check(self) -> dict:
        """Compiles the model as ``servoscope check`` does; returns the number of blocks
        and states, raises `ModelError` when it does not compile."""
        return self._native.check()

    def with_parameters(self, values: Optional[Mapping] = None, **more) -> "Model":
        """A copy of the model with these parameter values (SI or expressions)."""
        return Model(self._native.with_parameters({**(values or {}), **more}))

    def simulate_arrays(
        self,
        data=None,
        t_end=None,
        solver=None,
        dt=None,
        rtol=None,
        set=None,
        probes: Iterable[str] = (),
        progress=None,
    ):
        """The library's simulation as `run` wraps it, without the DataFrame: returns the
        time array and a dict of (SI unit, values array) by channel. `data` is one
        Experiment (or what `Experiment` takes)."""
        exp = None if data is None else _one_experiment(data)
        (time, channels), undriven = self._native.simulate(
            _options(solver, dt, rtol, set), exp, t_end, list(probes), progress
        )
        for line in undriven:
            warnings.warn(line, stacklevel=3)
        return time, {name: (unit, values) for name, unit, values in channels}

    def run(
        self,
        data=None,
        t_end: Optional[float] = None,
        solver: Optional[str] = None,
        dt: Optional[float] = None,
        set: Optional[Mapping] = None,
        rtol: Optional[float] = None,
        probes: Iterable[str] = (),
        progress=True,
    ) -> pd.DataFrame:
        """Simulates as ``servoscope run`` does and returns a DataFrame: time index in s,
        one column per outport (and probe), SI units in ``df.attrs["units"]``.

        `data` (a DataFrame, a dict of numpy arrays, a CSV path or an Experiment) drives
        the inports named after its columns, outputs at its time stamps; without it the
        run goes from 0 to `t_end` (the model's own end time by default). `solver`
        ("stiff", "rodas4", "dopri5", "rk4", ...), `dt` and `rtol` override the model's
        settings; `set` maps parameter names to SI values or expressions with units.
        `progress`: True shows a tqdm bar where tqdm is installed, a callable receives
        the fraction done. Ctrl-C stops the run with KeyboardInterrupt.
        """
        with fraction_progress(progress, "simulating") as callback:
            time, channels = self.simulate_arrays(data, t_end, solver, dt, rtol, set, probes, callback)
        df = pd.DataFrame(
            {name: values for name, (_, values) in channels.items()},
            index=pd.Index(time, name="t", copy=False),
            copy=False,
        )
        df.attrs["units"] = {name: unit for name, (unit, _) in channels.items()}
        return df

    def compare(self, experiments, solver=None, dt=None, rtol=None, set=None) -> Comparison:
        """How far the model is from the measurements, as ``servoscope compare``:
        a table per experiment and channel (NRMSE, max error, chi2/N) and the failure
        regions."""
        cmp_text, regions_text = self._native.compare(natives(experiments), _options(solver, dt, rtol, set))
        return Comparison.from_json(cmp_text, regions_text)

    def fit(
        self,
        experiments,
        params: Optional[Iterable[str]] = None,
        solver=None,
        dt=None,
        rtol=None,
        set=None,
        progress=True,
        starts: int = 1,
        seed: int = 1,
    ):
        """Calibrates the uncertain parameters (every one with bounds, or `params`) on
        the experiments as ``servoscope fit`` does. Returns the fitted Model (its version
        recorded in its history) and a `FitResult` with estimates, uncertainties and
        correlations. `starts` > 1 also fits from starts drawn uniformly over the bounds
        (start k from stream k of `seed`) and keeps the lowest chi-square, as
        ``servoscope fit --starts`` does. `progress`: True shows a tqdm status line where
        tqdm is installed, a callable receives status lines. Ctrl-C stops the fit."""
        with status_progress(progress, "fitting") as callback:
            native, fit_text, before, after, correlated = self._native.fit(
                natives(experiments),
                _options(solver, dt, rtol, set),
                None if params is None else list(params),
                callback,
                starts,
                seed,
            )
        return Model(native), _fit_result(fit_text, before, after, correlated)

    def diagnose(
        self,
        experiments,
        only: Optional[Iterable[str]] = None,
        progress=True,
        solver=None,
        dt=None,
        rtol=None,
        set=None,
    ):
        """Which catalogued effect the model misses, if any, as ``servoscope diagnose``:
        calibrates, tries the effects (those of `only` when given) on every block they
        fit and judges them. Returns a `Diagnosis`. `progress` as for `fit`; Ctrl-C
        stops the diagnosis."""
        from .diagnosis import Diagnosis

        with status_progress(progress, "diagnosing") as callback:
            native = self._native.diagnose(
                natives(experiments),
                _options(solver, dt, rtol, set),
                None if only is None else list(only),
                callback,
            )
        return Diagnosis(native)

    def save(self, path, overwrite: bool = False) -> None:
        """Writes the model (RON) atomically; never over the file it was loaded from
        unless `overwrite` is true."""
        self._native.save(os.fspath(path), overwrite)

    def to_ron(self) -> str:
        """The model as RON text, as `save` writes it."""
        return self._native.to_ron()

    def report(self, experiments, path, title=None, solver=None, dt=None, rtol=None, set=None) -> str:
        """Writes the HTML report of the model against the experiments into the folder
        `path` (as ``servoscope compare --report``); returns the path of index.html."""
        index = self._native.report(natives(experiments), os.fspath(path), _options(solver, dt, rtol, set), title)
        return os.fspath(index)

    def __repr__(self) -> str:
        return repr(self._native)


def _one_experiment(data) -> "_native.Experiment":
    if isinstance(data, Experiment):
        return data._native
    return Experiment(data)._native
