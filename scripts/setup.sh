#!/usr/bin/env bash
# Installs what tagrasp needs on a bare Debian/Ubuntu machine: the software GPU (Vulkan lavapipe,
# GL llvmpipe), Xvfb for the real-window screenshot, and the X11/Wayland/xkbcommon runtime
# libraries that winit loads. Safe to run again; does nothing when everything is present.
# Slurm and munge, for the job-array test, are installed by scripts/slurm_local.sh (scripts/test.sh).
set -euo pipefail

packages=(
  mesa-vulkan-drivers libvulkan1 libgl1 libegl1 libgles2 libgl1-mesa-dri
  xvfb xauth
  libx11-6 libxcursor1 libxi6 libxrandr2 libx11-xcb1 libxkbcommon0 libxkbcommon-x11-0
  libwayland-client0 libwayland-cursor0 libwayland-egl1
  pkg-config
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

command -v cargo >/dev/null || { echo "setup: cargo not found: install Rust with rustup first" >&2; exit 1; }

# The Python MCAP reader that app/tests/mcap.rs reads tagrasp's MCAP files back with.
python3 -c 'import mcap' 2>/dev/null || python3 -m pip install --user --quiet mcap 2>/dev/null || python3 -m pip install --user --quiet --break-system-packages mcap
