"""`Diagnosis`: which effect a model misses, the candidates behind the verdict, the
error ladder and the improved model."""

from __future__ import annotations

import json
import os
from typing import Optional

import pandas as pd

from . import _native
from .model import Model


class Diagnosis:
    """The outcome of `Model.diagnose`: the ``verdict`` (an effect id or "none") and its
    ``block``, the ``summary`` in words, the ranked ``candidates``, the calibrated
    parameters and the error ``ladder``; ``apply()`` gives the improved model."""

    def __init__(self, native: "_native.Diagnosis"):
        self._native = native
        self._data = json.loads(native.to_json())

    @property
    def verdict(self) -> str:
        """The id of the missing effect, or "none"."""
        return self._native.verdict

    @property
    def block(self) -> Optional[str]:
        """The block the verdict's effect goes on, or None."""
        return self._native.block

    @property
    def summary(self) -> str:
        """The verdict in words."""
        return self._native.summary

    @property
    def n_residuals(self) -> int:
        """The number of residuals the chi-squares are over."""
        return self._data["n_residuals"]

    @property
    def baseline_error(self) -> float:
        """Mean NRMSE (fraction) of the model as given."""
        return self._data["baseline"]["error"]

    @property
    def calibrated_error(self) -> float:
        """Mean NRMSE (fraction) of the calibrated model."""
        return self._data["calibrated"]["error"]

    @property
    def calibrated(self) -> pd.DataFrame:
        """The calibrated parameters: value and 1-sigma (SI)."""
        params = self._data["calibrated"]["params"]
        return pd.DataFrame(
            [(k, v, s) for k, (v, s) in params.items()], columns=["parameter", "value", "std"]
        ).set_index("parameter")

    @property
    def unexplained(self) -> pd.DataFrame:
        """The channels the final model (the verdict, else the calibration) still misses
        clearly, worst first: chi2 per sample (1 at the noise), the experiment with the
        largest NRMSE, and where the misfit is largest, in words. No effect of the
        catalog repairs these."""
        rows = [
            {
                "channel": u["channel"],
                "chi2_per_n": u["dispersion"],
                "worst_experiment": u["worst"][0],
                "worst_error": u["worst"][1],
                "places": u["places"],
            }
            for u in self._data["unexplained"]
        ]
        columns = ["channel", "chi2_per_n", "worst_experiment", "worst_error", "places"]
        return pd.DataFrame(rows, columns=columns).set_index("channel")

    @property
    def candidates(self) -> pd.DataFrame:
        """The ranked (effect, block) candidates: NRMSE, chi2/N, penalised likelihood
        gain (BIC) and its cross-validated counterpart, significance, evidence and the
        effect's fitted parameters (value, 1-sigma)."""
        n = max(self.n_residuals, 1)
        rows = [
            {
                "rank": i + 1,
                "effect": c["effect"],
                "block": c["block"],
                "error": c["error"],
                "chi2_per_n": c["chi2"] / n,
                "bic_gain": c["bic_gain"],
                "cv_gain": c["cv_gain"],
                "significant": c["significant"],
                "evidence": c["evidence"],
                "params": {k: tuple(v) for k, v in c["params"].items()},
            }
            for i, c in enumerate(self._data["candidates"])
        ]
        columns = ["rank", "effect", "block", "error", "chi2_per_n", "bic_gain", "cv_gain", "significant", "evidence", "params"]
        return pd.DataFrame(rows, columns=columns).set_index("rank")

    @property
    def ladder(self) -> list:
        """The error ladder as (label, mean NRMSE %) steps: baseline (or the model's
        earlier versions on these experiments), calibrated, the verdict."""
        return self._native.ladder()

    def to_dict(self) -> dict:
        """Everything the diagnosis found, as plain data."""
        return self._data

    def apply(self) -> Model:
        """The improved model: the verdict's effect added with its fitted values (or the
        calibrated model when nothing is missing), its version recorded in its history."""
        return Model(self._native.apply())

    def report(self, path, title: Optional[str] = None) -> str:
        """Writes the diagnosis report (HTML) into the folder `path`; returns the path
        of its index.html."""
        return os.fspath(self._native.report(os.fspath(path), title))

    def __repr__(self) -> str:
        return f"Diagnosis(verdict={self.verdict!r}, block={self.block!r})"
