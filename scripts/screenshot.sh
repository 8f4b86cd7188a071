#!/usr/bin/env bash
# Opens a bundled object in a real tagrasp window under Xvfb and saves a screenshot of the window.
#   scripts/screenshot.sh [OBJECT] [OUT.png]      (defaults: mug, screenshots/gui_mug.png)
# Needs xvfb-run and a software GPU (mesa-vulkan-drivers for lavapipe, or GL llvmpipe).
set -euo pipefail
cd "$(dirname "$0")/.."
object="${1:-mug}"
out="${2:-screenshots/gui_${object}.png}"
mkdir -p "$(dirname "$out")"
cargo build -p tagrasp --quiet
bin="${CARGO_TARGET_DIR:-target}/debug/tagrasp"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
rm -f "$out"
timeout 300 xvfb-run -a -s "-screen 0 1400x900x24" \
    "$bin" gui --object "$object" --screenshot "$out" --exit-after-screenshot
test -s "$out" || { echo "no screenshot written to $out" >&2; exit 1; }
echo "wrote $out"
