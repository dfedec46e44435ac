"""Measurements: experiments built from DataFrames, dicts of numpy arrays or CSV files,
and suites of them."""

from __future__ import annotations

import os
from typing import Iterable, Mapping, Optional

import numpy as np
import pandas as pd

from . import _native

TIME_COLUMNS = ("t", "time")


def _floats(values) -> np.ndarray:
    """A contiguous float64 array of `values` (no copy when it already is one)."""
    return np.ascontiguousarray(values, dtype=np.float64)


class Experiment:
    """One measured run: time (s), columns in SI named after the model's ports, and the
    parameter values (SI) that belong to it (e.g. the load of a bench run).

    ``Experiment(data, name=None, params=None)`` takes a DataFrame (time in the index,
    or in a ``t`` or ``time`` column), a dict of arrays (with a ``t`` or ``time`` entry)
    or the path of a CSV file.
    """

    def __init__(self, data, name: Optional[str] = None, params: Optional[Mapping] = None):
        if isinstance(data, _native.Experiment):
            self._native = data
        elif isinstance(data, (str, os.PathLike)):
            self._native = _native.Experiment.from_csv(os.fspath(data), [])
        elif isinstance(data, pd.DataFrame):
            self._native = _from_dataframe(data, name or data.attrs.get("name", "data"), params)
        elif isinstance(data, Mapping):
            self._native = _from_mapping(data, name or "data", params)
        else:
            raise TypeError(
                "an Experiment is built from a DataFrame, a dict of arrays or a CSV path, "
                f"not {type(data).__name__}"
            )

    @classmethod
    def from_csv(cls, path, maps: Iterable[str] = ()) -> "Experiment":
        """Reads a CSV file as the CLI's ``--data`` does; ``maps`` are ``--map``
        bindings such as ``"x=EXP_PosFb:mm"``."""
        return cls(_native.Experiment.from_csv(os.fspath(path), list(maps)))

    @classmethod
    def from_arrays(cls, time, columns: Mapping, name: str = "data", params=None) -> "Experiment":
        """An experiment from a time array (s) and a mapping of column arrays (SI)."""
        pairs = [(str(k), _floats(v)) for k, v in columns.items()]
        native = _native.Experiment.from_arrays(name, _floats(time), pairs, _params(params))
        return cls(native)

    @property
    def name(self) -> str:
        """The experiment's name (a CSV file's stem)."""
        return self._native.name

    @property
    def params(self) -> dict:
        """The parameter values (SI) that belong to this experiment."""
        return self._native.params

    @property
    def time(self) -> np.ndarray:
        """The time stamps (s)."""
        return self._native.time()

    def to_dataframe(self) -> pd.DataFrame:
        """The data as a DataFrame: time index in s, one column per signal, SI."""
        columns = dict(self._native.columns())
        df = pd.DataFrame(columns, index=pd.Index(self._native.time(), name="t"))
        df.attrs["name"] = self.name
        return df

    def __repr__(self) -> str:
        return repr(self._native)


def _params(params) -> Optional[dict]:
    return None if params is None else {str(k): float(v) for k, v in params.items()}


def _from_mapping(data: Mapping, name: str, params) -> "_native.Experiment":
    key = next((k for k in TIME_COLUMNS if k in data), None)
    if key is None:
        raise _native.DataError(f"{name}: no time entry (name it 't' or 'time')")
    columns = [(str(k), _floats(v)) for k, v in data.items() if k != key]
    return _native.Experiment.from_arrays(name, _floats(data[key]), columns, _params(params))


def _from_dataframe(df: pd.DataFrame, name: str, params) -> "_native.Experiment":
    key = next((k for k in TIME_COLUMNS if k in df.columns), None)
    if key is None:
        time = df.index.to_numpy(dtype=np.float64)
        columns = [(str(k), _floats(df[k].to_numpy())) for k in df.columns]
    else:
        time = df[key].to_numpy(dtype=np.float64)
        columns = [(str(k), _floats(df[k].to_numpy())) for k in df.columns if k != key]
    return _native.Experiment.from_arrays(name, _floats(time), columns, _params(params))


class Suite(list):
    """A list of experiments: read from a suite file (RON) or built from DataFrames."""

    @classmethod
    def read(cls, path) -> "Suite":
        """Every experiment of a suite file, with its column maps and parameter values."""
        return cls(Experiment(e) for e in _native.Experiment.read_suite(os.fspath(path)))

    @classmethod
    def from_dataframes(cls, frames: Mapping[str, pd.DataFrame], params: Optional[Mapping] = None) -> "Suite":
        """A suite from DataFrames by experiment name; ``params`` maps a name to its
        parameter values."""
        params = params or {}
        return cls(Experiment(df, name=name, params=params.get(name)) for name, df in frames.items())

    def select(self, *names: str) -> "Suite":
        """The experiments with these names, in this order."""
        by_name = {e.name: e for e in self}
        return Suite(by_name[n] for n in names)


def as_experiments(data) -> list:
    """The experiments of `data`: an Experiment, a Suite or list, a DataFrame, a dict
    of arrays, a CSV path or a suite path (``.ron``)."""
    if isinstance(data, Experiment):
        return [data]
    if isinstance(data, (str, os.PathLike)):
        if os.fspath(data).endswith(".ron"):
            return list(Suite.read(data))
        return [Experiment(data)]
    if isinstance(data, (pd.DataFrame, Mapping)):
        return [Experiment(data)]
    return [e if isinstance(e, Experiment) else Experiment(e) for e in data]


def natives(data) -> list:
    """The native experiments of `data` (see `as_experiments`)."""
    return [e._native for e in as_experiments(data)]
