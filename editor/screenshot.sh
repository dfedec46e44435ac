#!/usr/bin/env bash
# Starts the real editor window under Xvfb with the reference model, a generated
# step measurement and one run, and saves a PNG screenshot (default docs/editor.png).
# Needs: xvfb, imagemagick (`import`) and Mesa's software GL (libgl1-mesa-dri).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-docs/editor.png}"
for tool in Xvfb import; do
    command -v "$tool" >/dev/null || { echo "missing $tool: apt-get install xvfb imagemagick" >&2; exit 1; }
done
cargo build -q -p servoscope-editor
tmp="$(mktemp -d)"
trap 'kill "${app:-}" "${xvfb:-}" 2>/dev/null || true; rm -rf "$tmp"' EXIT
# A bench-like file: a 1 mm command step at 0.1 s and a first-order 'measured' x.
awk 'BEGIN { print "time,x_cmd [mm],x [mm]";
    for (i = 0; i <= 1100; i++) { t = i / 1000; c = (t >= 0.1) ? 1 : 0;
        x = (t >= 0.1) ? 1 - exp(-(t - 0.1) / 0.04) : 0; printf "%.3f,%g,%.5f\n", t, c, x } }' \
    > "$tmp/step.csv"
display=":$((90 + RANDOM % 100))"
Xvfb "$display" -screen 0 1400x900x24 >/dev/null 2>&1 &
xvfb=$!
sleep 1
DISPLAY="$display" LIBGL_ALWAYS_SOFTWARE=1 SERVOSCOPE_CONFIG_DIR="$tmp/config" \
    WAYLAND_DISPLAY= target/debug/servoscope-editor models/ddv_actuator.ron \
    --csv "$tmp/step.csv" --run &
app=$!
sleep "${WAIT:-12}"
mkdir -p "$(dirname "$out")"
DISPLAY="$display" import -window root "$out"
echo "saved $out ($(du -k "$out" | cut -f1) KB)"
