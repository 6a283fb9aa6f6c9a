"""bench/paper.py is documentation that runs: its smoke mode must produce the
results table, the plots and the pictures."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from helpers import REPO


@pytest.mark.gl
def test_paper_script_smoke_run(tmp_path):
    res = subprocess.run([sys.executable, str(REPO / "bench" / "paper.py"), "--smoke", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    table = (tmp_path / "RESULTS.md").read_text()
    assert "| points acquired | 720,000 |" in table and "point playback, play's default method (fps)" in table
    for name in ("paper_stages.png", "paper_lod_sweep.png", "paper_points_per_frame.png", "paper_boxes_sky.png",
                 "paper_boxes_still_lod.png", "paper_boxes_playback.png"):
        assert (tmp_path / name).stat().st_size > 1000, name
    data = json.loads((tmp_path / "results" / "boxes.json").read_text())
    assert data["points"] > 1000 and len(data["points_per_frame"]) == 8
    assert data["playback_fps"] > 0 and data["playback_compute_fps"] > 0 and len(data["mu_sweep"]) >= 3
    assert data["playback_method"] in ("cpu", "compute")  # auto: cpu on software GL
