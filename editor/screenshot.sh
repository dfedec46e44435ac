#!/usr/bin/env bash
# Starts the real editor window under Xvfb and saves a PNG screenshot of one scene:
#   reference  the reference model, a generated step measurement and one run (default)
#   scratch    a model as built from the palette: step -> first_order_lag -> outport, run
#   diagnose   that model diagnosed on a measured lag of another time constant
# Usage: editor/screenshot.sh [out.png] [scene]   (default docs/editor.png reference)
# Needs: xvfb, imagemagick (`import`) and Mesa's software GL (libgl1-mesa-dri).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-docs/editor.png}"
scene="${2:-reference}"
for tool in Xvfb import; do
    command -v "$tool" >/dev/null || { echo "missing $tool: apt-get install xvfb imagemagick" >&2; exit 1; }
done
cargo build -q -p servoscope-editor
tmp="$(mktemp -d)"
trap 'kill "${app:-}" "${xvfb:-}" 2>/dev/null || true; rm -rf "$tmp"' EXIT
# A first-order lag y = lag(step) with time constant TAU, sampled every ms for 1 s.
lag_csv() {
    awk -v tau="$1" 'BEGIN { print "time,y";
        for (i = 0; i <= 1000; i++) { t = i / 1000; printf "%.3f,%.6f\n", t, 1 - exp(-t / tau) } }'
}
cat > "$tmp/lag.ron" <<'RON'
Model(
    name: "lag",
    parameters: {"tau": (value: 0.25, unit: "s", bounds: (0.02, 1.0))},
    outports: [(name: "y", from: "first_order_lag1.y")],
    blocks: {
        "step1": (kind: "step"),
        "first_order_lag1": (kind: "first_order_lag", params: {"tau": "tau"}),
    },
    wires: [(from: "step1.y", to: ["first_order_lag1.u"])],
    simulation: (solver: "rk4", dt: 0.001, t_end: 1.0),
    layout: {"step1": (0.0, 0.0), "first_order_lag1": (200.0, 0.0), "out:y": (420.0, 0.0)},
)
RON
case "$scene" in
    reference)
        # A bench-like file: a 1 mm command step at 0.1 s and a first-order 'measured' x.
        awk 'BEGIN { print "time,x_cmd [mm],x [mm]";
            for (i = 0; i <= 1100; i++) { t = i / 1000; c = (t >= 0.1) ? 1 : 0;
                x = (t >= 0.1) ? 1 - exp(-(t - 0.1) / 0.04) : 0; printf "%.3f,%g,%.5f\n", t, c, x } }' \
            > "$tmp/step.csv"
        args=(models/ddv_actuator.ron --csv "$tmp/step.csv" --run) ;;
    scratch) args=("$tmp/lag.ron" --run) ;;
    diagnose)
        lag_csv 0.08 > "$tmp/bench.csv"
        args=("$tmp/lag.ron" --csv "$tmp/bench.csv" --run --diagnose) ;;
    *) echo "unknown scene $scene: reference, scratch or diagnose" >&2; exit 1 ;;
esac
display=":$((90 + RANDOM % 100))"
Xvfb "$display" -screen 0 1400x900x24 >/dev/null 2>&1 &
xvfb=$!
sleep 1
DISPLAY="$display" LIBGL_ALWAYS_SOFTWARE=1 SERVOSCOPE_CONFIG_DIR="$tmp/config" \
    WAYLAND_DISPLAY= "${CARGO_TARGET_DIR:-target}/debug/servoscope-editor" "${args[@]}" &
app=$!
sleep "${WAIT:-12}"
mkdir -p "$(dirname "$out")"
DISPLAY="$display" import -window root "$out"
echo "saved $out ($(du -k "$out" | cut -f1) KB)"
