#!/usr/bin/env bash
# Lint: ruff's checks ([tool.ruff] in pyproject.toml) and import-linter's
# contracts on the package tiers ([tool.importlinter]: layers, GL only in
# skypoint.gl, no cycles). Installs both into .venv when missing.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv/bin/ruff ] || [ ! -x .venv/bin/lint-imports ]; then
    # the version specs have one home: pyproject's optional-dependencies "lint"
    spec=$(.venv/bin/python -c "import tomllib; print(*tomllib.load(open('pyproject.toml', 'rb'))['project']['optional-dependencies']['lint'])")
    .venv/bin/pip install -q $spec
fi
.venv/bin/ruff check skypoint cli bench tests samples scripts
.venv/bin/lint-imports
# cli/ is installed as skypoint.cli but lies outside the folder import-linter walks
if grep -rnE '^\s*(import|from)\s+(moderngl|moderngl_window|glcontext)\b' cli; then
    echo "lint: cli/ imports GL directly; GL belongs in skypoint/gl/" >&2
    exit 1
fi
