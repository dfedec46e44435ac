"""Ctrl-C (a real SIGINT) stops a long run, fit or diagnosis with KeyboardInterrupt, and
the model still works afterwards."""

import os
import signal
import threading
import time

import pytest

import servoscope
from conftest import DDV


def interrupted_after(seconds, call):
    """Sends SIGINT to this process after `seconds`; returns how long `call` took to
    raise KeyboardInterrupt."""
    # Python's own Ctrl-C handler, as in a console or Jupyter: a process started in the
    # background by a non-interactive shell inherits SIGINT ignored.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(seconds, os.kill, args=(os.getpid(), signal.SIGINT))
    start = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            call()
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    return time.perf_counter() - start


def test_sigint_stops_a_long_run_cleanly():
    model = servoscope.load(DDV)
    # 1e8 fixed steps: minutes of work, stopped within a progress report
    took = interrupted_after(0.5, lambda: model.run(t_end=10.0, solver="rk4", dt=1e-7, progress=False))
    assert took < 10.0
    assert len(model.run(t_end=0.1, progress=False)) == 101


def test_sigint_stops_a_diagnosis_cleanly():
    model = servoscope.load(DDV)
    rig = servoscope.demo_rig(["step_small", "sine_low"])
    # the whole catalog on two experiments: tens of seconds, stopped within a few
    took = interrupted_after(1.0, lambda: model.diagnose(rig, progress=False))
    assert took < 8.0
    assert model.compare(rig).error > 0
