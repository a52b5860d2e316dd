#!/bin/sh
# Screenshots of a recorded run in the real Rerun viewer, as a user opens it: the map with
# its legend, and the negotiation. Needs Xvfb and Mesa's software Vulkan driver (Debian:
# apt-get install xvfb mesa-vulkan-drivers); Rerun's GL renderer fails on R32Float
# textures under Mesa, so Vulkan it is.
#
#   tools/screenshot_review.sh demo.rrd docs/img        # writes review-map.png, review-negotiation.png
#
# PYTHON (default: python3 with fleet importable) and RERUN (default: the wheel's rerun)
# may be set in the environment; SIZE (default 1600x1000) is the window size.
set -eu
if [ $# -lt 1 ] || [ $# -gt 2 ]; then
    echo "usage: $0 RUN.rrd [OUT_DIR]  (OUT_DIR defaults to docs/img)" >&2
    exit 2
fi
rrd=$1
out=${2:-docs/img}
python=${PYTHON:-python3}
size=${SIZE:-1600x1000}
if [ ! -f "$rrd" ]; then
    echo "$0: $rrd: no such recording; run 'fleet demo' first or pass a run's .rrd" >&2
    exit 2
fi
command -v Xvfb >/dev/null || { echo "$0: Xvfb not found; apt-get install xvfb mesa-vulkan-drivers" >&2; exit 2; }
rerun=${RERUN:-$("$python" -c 'from fleet.recording.viewer import rerun_executable; print(rerun_executable())')}
mkdir -p "$out"
work=$(mktemp -d)
xvfb_pid=
cleanup() {
    [ -n "$xvfb_pid" ] && kill "$xvfb_pid" 2>/dev/null || true
    rm -rf "$work"
}
trap cleanup EXIT INT TERM

# A free display number: Xvfb writes the one it took to the descriptor we give it.
width=${size%x*}
height=${size#*x}
Xvfb -displayfd 3 -screen 0 "${width}x${height}x24" -nolisten tcp 3>"$work/display" 2>"$work/xvfb.log" &
xvfb_pid=$!
for _ in $(seq 100); do [ -s "$work/display" ] && break; sleep 0.1; done
[ -s "$work/display" ] || { echo "$0: Xvfb did not start: $(cat "$work/xvfb.log")" >&2; exit 1; }
export DISPLAY=":$(cat "$work/display")"
export WGPU_BACKEND=vulkan
unset WAYLAND_DISPLAY

shot() {  # shot NAME INFO_TAB PLOTS_TAB FOCUS
    "$python" -m fleet.recording.layout_file "$rrd" "$work/$1.rbl" --info-tab "$2" \
        --plots-tab "$3" --focus "$4"
    # --port 0 and --bind 127.0.0.1: the viewer's own server takes a free loopback port.
    timeout 300 "$rerun" --bind 127.0.0.1 --port 0 --window-size "$size" \
        --screenshot-to "$work/$1.png" "$rrd" "$work/$1.rbl" >"$work/$1.log" 2>&1 \
        || { echo "$0: rerun failed for $1:" >&2; tail -5 "$work/$1.log" >&2; exit 1; }
    # The viewer renders at twice the window size; half of it, in 256 colours, is a small
    # file that still reads.
    "$python" -c 'import sys; from PIL import Image
image = Image.open(sys.argv[1]).convert("RGB")
image = image.resize((image.width // 2, image.height // 2), Image.Resampling.LANCZOS)
image.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(sys.argv[2], optimize=True)' \
        "$work/$1.png" "$out/$1.png"
    echo "wrote $out/$1.png"
}
shot review-map Legend Telemetry map
shot review-negotiation Legend Negotiation plots
