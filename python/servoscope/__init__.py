"""Servoscope from Python: block-diagram models of electrohydraulic actuators, run,
compared with measurements, calibrated and diagnosed, with numpy and pandas results.

    import servoscope
    model = servoscope.load("models/ddv_actuator.ron")
    sim = model.run("step.csv")                 # a pandas.DataFrame, time in s
    d = model.diagnose(servoscope.Suite.read("suite.ron"))
    improved = d.apply()

Values are SI throughout; units are in ``df.attrs["units"]``. Errors raise
``ServoscopeError`` subclasses carrying the CLI's one-line messages.
"""

from ._native import (
    DataError,
    ModelError,
    ServoscopeError,
    SimulationError,
    UsageError,
)
from .data import Experiment, Suite
from .diagnosis import Diagnosis
from .model import Comparison, FitResult, Model, Parameter, Port, load, loads
from .catalog import demo_rig, effects, reference_model

__all__ = [
    "load",
    "loads",
    "effects",
    "reference_model",
    "demo_rig",
    "Model",
    "Parameter",
    "Port",
    "Experiment",
    "Suite",
    "Comparison",
    "FitResult",
    "Diagnosis",
    "ServoscopeError",
    "ModelError",
    "DataError",
    "SimulationError",
    "UsageError",
]
