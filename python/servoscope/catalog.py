"""The effect catalog and the built-in example (the reference actuator and the demo's
rig with a hidden effect)."""

from __future__ import annotations

from typing import Iterable, Optional

import pandas as pd

from . import _native
from .data import Experiment, Suite
from .model import Model


def effects() -> pd.DataFrame:
    """The catalog of effects a diagnosis tries, indexed by id: the block kinds each
    attaches to, its parameters (name, lower bound, upper bound, unit), what it models
    and the symptom it explains."""
    rows = _native.effects()
    return pd.DataFrame(rows).set_index("id")


def reference_model() -> Model:
    """The reference DDV actuator (models/ddv_actuator.ron), built into the package."""
    return Model(_native.reference_model())


def demo_rig(names: Optional[Iterable[str]] = None) -> Suite:
    """Measurements of the rig of ``servoscope demo``: the reference actuator with an
    effect its model lacks, on the reference experiments ``names`` (step_small,
    step_large, sine_low, sweep_small, sweep_large, load_hold; all by default) with
    seeded sensor noise."""
    natives = _native.demo_rig(None if names is None else list(names))
    return Suite(Experiment(e) for e in natives)
