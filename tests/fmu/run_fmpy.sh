#!/usr/bin/env bash
# FMUs checked by FMPy: builds the release CLI and the FMU runtime library, installs FMPy
# into a virtual environment (under target/) and runs tests/fmu/test_fmpy.py.
set -euo pipefail
cd "$(dirname "$0")/../.."
target="${CARGO_TARGET_DIR:-target}"
cargo build --release -p servoscope -p servoscope-fmu
if ! python3 -m venv --help >/dev/null 2>&1; then
    apt-get update && apt-get install -y python3-venv
fi
venv="$target/fmpy-venv"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check fmpy pytest numpy
SERVOSCOPE_BIN="$target/release/servoscope" "$venv/bin/python" -m pytest -q tests/fmu
