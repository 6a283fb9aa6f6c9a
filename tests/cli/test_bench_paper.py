"""bench/paper.py is documentation that runs: its smoke mode must produce the
results table, the plots and the pictures."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from helpers import REPO


@pytest.mark.gl
def test_paper_script_smoke_run(tmp_path):
    # bench scripts import bench/_common.py through their own folder on sys.path
    env = {k: v for k, v in os.environ.items() if k != "PYTHONSAFEPATH"}
    res = subprocess.run([sys.executable, str(REPO / "bench" / "paper.py"), "--smoke", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=600, env=env)
    assert res.returncode == 0, res.stderr[-2000:]
    table = (tmp_path / "RESULTS.md").read_text()
    assert "| points acquired | 720,000 |" in table and "point playback, play's default method (fps)" in table
    for name in ("paper_stages.png", "paper_lod_sweep.png", "paper_points_per_frame.png", "paper_boxes_sky.png",
                 "paper_boxes_still_lod.png", "paper_boxes_playback.png"):
        assert (tmp_path / name).stat().st_size > 1000, name
    doc = json.loads((tmp_path / "results" / "paper-boxes.json").read_text())
    assert doc["name"] == "paper-boxes" and "--smoke" in doc["command"] and doc["machine"]["cores"] > 0
    data = doc["results"]
    assert data["smoke"] is True
    assert data["points"] > 1000 and len(data["points_per_frame"]) == 8
    assert data["playback_fps"] > 0 and data["playback_compute_fps"] > 0 and len(data["mu_sweep"]) >= 3
    assert data["playback_method"] in ("cpu", "compute")  # auto: cpu on software GL
