"""Ctrl-C (a real SIGINT) stops a long run with KeyboardInterrupt, and the model still works."""

import os
import signal
import threading
import time

import pytest

import servoscope
from conftest import DDV


def test_sigint_stops_a_long_run_cleanly():
    model = servoscope.load(DDV)
    timer = threading.Timer(0.5, os.kill, args=(os.getpid(), signal.SIGINT))
    start = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            # 1e8 fixed steps: minutes of work, stopped within a progress report
            model.run(t_end=10.0, solver="rk4", dt=1e-7, progress=False)
    finally:
        timer.cancel()
    assert time.perf_counter() - start < 10.0
    assert len(model.run(t_end=0.1, progress=False)) == 101
