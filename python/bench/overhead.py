"""What `Model.run` costs over the library call it wraps, on the reference sweep.

The raw call is the native `simulate` on an experiment built beforehand: the engine's
run returning numpy arrays, no DataFrame. `Model.run` adds taking the input arrays,
the warnings and the DataFrame. Prints the best and the median time of each over the
repetitions (taking turns) and their ratios to the raw call.

    python python/bench/overhead.py [repetitions]
"""

import pathlib
import statistics
import sys
import time

import numpy as np

import servoscope

REPO = pathlib.Path(__file__).resolve().parents[2]
OPTIONS = {"solver": None, "dt": None, "rtol": None, "set": None}


def sweep(length=8.0, amplitude=5e-3):
    """The reference sweep's inputs: a log chirp 0.5 -> 40 Hz over 8 s at 1 kHz."""
    t = np.arange(int(round(length * 1000)) + 1) * 1e-3
    f0, f1 = 0.5, 40.0
    phase = 2 * np.pi * f0 * length / np.log(f1 / f0) * ((f1 / f0) ** (t / length) - 1)
    return {"t": t, "x_cmd": amplitude * np.sin(phase), "f_load": np.zeros_like(t)}


def seconds(call):
    start = time.perf_counter()
    call()
    return time.perf_counter() - start


def interleaved(calls: dict, repetitions: int) -> dict:
    """Times of each call over the repetitions, the calls taking turns so that a machine
    busy with other work slows them alike."""
    times = {name: [] for name in calls}
    for _ in range(repetitions):
        for name, call in calls.items():
            times[name].append(seconds(call))
    return times


def main():
    repetitions = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    model = servoscope.load(REPO / "models" / "ddv_actuator.ron")
    data = sweep()
    native_exp = servoscope.Experiment(data, name="sweep_large")._native
    raw = lambda: model._native.simulate(OPTIONS, native_exp, None, [], None)  # noqa: E731
    wrapped = lambda: model.run(data, progress=False)  # noqa: E731
    with_bar = lambda: model.run(data)  # noqa: E731
    raw(), wrapped()  # warm up
    times = interleaved({"raw": raw, "run": wrapped, "bar": with_bar}, repetitions)
    best = {k: min(v) for k, v in times.items()}
    median = {k: statistics.median(v) for k, v in times.items()}
    print(f"reference sweep (8 s at 1 kHz, {len(data['t'])} samples), {repetitions} runs each, interleaved")
    print("                                     best     median   ratio (best, median)")
    for key, label in [("raw", "library call (native simulate)"), ("run", "model.run(progress=False)"), ("bar", "model.run() with its tqdm bar")]:
        print(
            f"{label:<32} {1e3 * best[key]:8.2f} ms {1e3 * median[key]:8.2f} ms"
            f"   {best[key] / best['raw']:.3f}  {median[key] / median['raw']:.3f}"
        )


if __name__ == "__main__":
    main()
