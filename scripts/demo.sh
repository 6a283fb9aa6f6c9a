#!/usr/bin/env bash
# Set up skypoint and run the main job on the bundled townscape sample:
# generate it, preprocess the flythrough into a point database lit by the
# CIE clear sky and the sun, and export the point playback as an MP4.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
SP=.venv/bin/skypoint
OUT=demo-out
mkdir -p "$OUT"
start=$(date +%s)
$SP sample townscape --out "$OUT/townscape"
# --max-splat-px 2: splats reach at most 2 px, so near walls do not overhang
# their silhouettes (docs/database.md, "Coverage and surfels")
$SP preprocess "$OUT/townscape/scene.obj" --path "$OUT/townscape/path.json" --sky "$OUT/townscape/sky.toml" \
    --db "$OUT/townscape.db" --max-splat-px 2
$SP export "$OUT/townscape.db" --out "$OUT/flythrough.mp4"
echo "demo finished in $(( $(date +%s) - start )) s: $(pwd)/$OUT/flythrough.mp4"
