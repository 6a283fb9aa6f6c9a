#!/usr/bin/env bash
# Set up (system packages, .venv, skypoint wheel + test dependencies) and run
# the whole test suite against the installed package: core tier (no GL), GL
# tier (EGL, llvmpipe without a GPU) and window tests (each starts its own Xvfb).
# Extra arguments go to pytest, e.g. bash scripts/test.sh -k sky
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --test
export SKYPOINT_TEST_INSTALLED=1
export PYTHONSAFEPATH=1  # `python -m` in subprocesses: no source tree on sys.path either
# The pytest script (not `python -m pytest`) keeps the source tree off sys.path,
# so `import skypoint` finds the installed wheel.
exec .venv/bin/pytest -q -rs -p no:cacheprovider "$@"   # -rs: a skip shows its reason
