#!/usr/bin/env bash
# The Python package checked from Python: builds the release CLI (the tests compare the
# package with it), installs the package with pip (maturin builds it, in release) into a
# virtual environment under target/ with the test dependencies, and runs python/tests.
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-target}"
mkdir -p "$target"
target="$(cd "$target" && pwd)"
CARGO_TARGET_DIR="$target" cargo build --release -p servoscope
if ! python3 -m venv --help >/dev/null 2>&1; then
    apt-get update && apt-get install -y python3-venv
fi
venv="$target/python-venv"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
pip=("$venv/bin/pip" install --quiet --disable-pip-version-check)
# Every test dependency is installed: no test may skip for lack of one.
"${pip[@]}" numpy pandas pytest matplotlib tqdm
CARGO_TARGET_DIR="$target" "${pip[@]}" --force-reinstall --no-deps ./python
SERVOSCOPE_BIN="$target/release/servoscope" MPLBACKEND=Agg \
    "$venv/bin/python" -m pytest -q -p no:cacheprovider python/tests
