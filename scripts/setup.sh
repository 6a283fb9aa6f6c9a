#!/usr/bin/env bash
# Set up skypoint on a fresh Debian/Ubuntu machine: system packages (apt-get),
# a virtual environment in .venv, and skypoint installed into it as a wheel
# (not editable, so the tests exercise what users install).
# Usage: bash scripts/setup.sh [--test]   (--test adds the test dependencies)
set -euo pipefail
cd "$(dirname "$0")/.."

APT_PACKAGES=(
  python3 python3-venv python3-pip        # the interpreter and venv
  libegl1 libegl-mesa0 libgl1-mesa-dri    # headless OpenGL 4.5 through EGL (Mesa llvmpipe without a GPU)
  libgl1 libglx-mesa0 libgles2            # GLX for windows (play), VTK's OpenGL
  libusb-1.0-0 libgomp1                   # open3d's native library needs these on a bare Debian
  libx11-6 libxrender1 libxext6 libxi6 libxrandr2 libxcursor1 libxinerama1 libxfixes3  # pyglet/VTK windows
  xvfb xauth xdotool                      # window tests: a virtual X server and real key events
)

need_apt=0
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || { need_apt=1; break; }
done
if [ "$need_apt" = 1 ]; then
  SUDO=""
  [ "$(id -u)" = 0 ] || SUDO="sudo"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${APT_PACKAGES[@]}"
fi

PY="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
extra=""
[ "${1:-}" = "--test" ] && extra="[test]"
# A wheel install, not -e: shaders and the CLI must come from the installed package.
# pip byte-compiles every installed file one at a time (~45 s of the install on
# 2 cores): instead compileall on all cores, leaving out the packages' own test
# suites (a file it cannot compile is compiled at import, if ever imported).
.venv/bin/python -m pip install -q --no-compile ".${extra}"
SITE=$(.venv/bin/python -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
.venv/bin/python -m compileall -qq -j 0 -x '[/\\]tests?[/\\]' "$SITE" || true
echo "skypoint installed in $(pwd)/.venv ($(.venv/bin/skypoint --version))"
