"""scripts/tables.py fills the generated blocks of markdown files from
bench/results/*.json, and --check says whether a file is up to date."""
from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _tables():
    spec = importlib.util.spec_from_file_location("skypoint_tables", REPO / "scripts" / "tables.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _result(folder: Path, name: str, results: dict) -> None:
    doc = {"name": name, "command": f"python bench/{name}.py", "date": "2030-01-02T03:04:05+00:00", "commit": "abc",
           "machine": {"cpu": "Test CPU", "cores": 3, "gl": "testgl"}, "results": results}
    (folder / f"{name}.json").write_text(json.dumps(doc))


def _block(name: str, body: str = "stale\n") -> str:
    return f"<!-- BEGIN GENERATED: {name} -->\n{body}<!-- END GENERATED: {name} -->\n"


@pytest.fixture
def root(tmp_path):
    results = tmp_path / "bench" / "results"
    results.mkdir(parents=True)
    _result(results, "sky", {"make_sky_ms": 3.5, "splits": [{"sky": "clear", "elements": 471, "ms": 40.0}]})
    _result(results, "still", {"elements": 471, "triangles": 3000, "still_frame": 4, "backend": "auto",
                               "still_repeat": 1, "still_full_s": 2.0, "still_lod_s": 1.9, "still_speedup": 1.05,
                               "still_mean_diff_8bit": 0.01, "still_max_diff_8bit": 1, "still_pixel_lod_s": 1.0,
                               "still_pixel_speedup": 2.0, "still_pixel_mean_diff_8bit": 0.2, "still_pool": 5,
                               "still_pool_lod_s": 0.5, "still_pool_speedup": 4.0,
                               "still_pool_mean_diff_8bit": 0.3, "still_pool_max_diff_8bit": 9})
    (tmp_path / "docs").mkdir()
    (tmp_path / "README.md").write_text("# title\n\n" + _block("summary") + "\ntext after\n")
    (tmp_path / "docs" / "bench.md").write_text(_block("sky") + "\n" + _block("fidelity"))
    return tmp_path


def test_fills_blocks_and_check_passes_after(root):
    tables = _tables()
    assert tables.main(["--root", str(root), "--check"]) == 1
    assert (root / "README.md").read_text().count("stale") == 1        # --check wrote nothing
    assert tables.main(["--root", str(root)]) == 0
    readme = (root / "README.md").read_text()
    assert "stale" not in readme and readme.startswith("# title\n\n<!-- BEGIN GENERATED: summary -->\n")
    assert readme.endswith("<!-- END GENERATED: summary -->\n\ntext after\n")
    assert "4.00×" in readme and "bench/results/still.json" in readme and "(Test CPU, 2030-01-02)" in readme  # the summary: file, cpu, date
    docs = (root / "docs" / "bench.md").read_text()
    assert "| clear | 471 | 40.0 |" in docs and "from bench/results/sky.json" in docs and "2030-01-02 03:04" in docs
    assert "(no results yet: run python bench/fidelity.py)" in docs
    assert tables.main(["--root", str(root), "--check"]) == 0             # up to date: a second fill is a no-op


def test_check_fails_when_results_change(root):
    tables = _tables()
    tables.main(["--root", str(root)])
    _result(root / "bench" / "results", "sky", {"make_sky_ms": 9.9, "splits": []})
    assert tables.run(root, check=True) == [root / "docs" / "bench.md"]


def test_unknown_block_names_the_file_and_block(root, capsys):
    tables = _tables()
    bad = root / "docs" / "bad.md"
    bad.write_text(_block("no-such-table"))
    assert tables.main(["--root", str(root)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "'no-such-table'" in err
    with pytest.raises(tables.TablesError, match="no '<!-- END GENERATED: sky -->'"):
        tables.fill("<!-- BEGIN GENERATED: sky -->\n", root / "bench" / "results", "x.md")


def test_relight_table_renders_every_sample_and_type(tmp_path):
    row = {"type": 12, "sun_altitude": 40.0, "sun_azimuth": 160.0, "mean_rel": 0.004, "p95_rel": 0.02,
           "bias_rel": -0.001, "lit_disagreement": 0.0, "relight_s_per_mpt": 1.5, "kernel_s_per_mpt": 0.2,
           "truth_mean_rel": 0.002, "direct_truth_mean_rel": 0.003}
    sample = {"points": 1000, "cells": 1024, "bits": 2, "bytes_per_point": 256, "stored_bytes_per_point": 60.0,
              "visibility_us_per_point": 900.0, "skies": [row, {**row, "type": 1}],
              "recolour": {"s_per_mpt": 40.0, "mean_rel": 0.01, "speedup": 26.7}}
    _result(tmp_path, "relight", {"frames": 6, "resolution": [192, 128], "reference": "direct",
                                  "reference_points": 4000, "samples": {"boxes": sample, "townscape": sample},
                                  "kernel": {"s_per_mpt": 0.2}, "sweep": [{"cells": 1024, "bits": 2}]})
    text = _tables().RENDERERS["relight"](tmp_path)
    assert text.count("| boxes | 12 |") == 1 and text.count("| townscape | 1 |") == 1
    assert "0.40%" in text and "26.7×" in text and "1024 × 2 bits" in text


def test_the_sunhours_table_shows_speed_error_and_the_grid_sweep(tmp_path):
    tables = _tables()
    sweep = {"grid_min": 16, "s_per_mpt": 3.0, "rays_per_point": 47.0, "median_abs_min": 0.0, "mean_abs_min": 0.4,
             "p95_abs_min": 4.0, "p99_abs_min": 9.0, "max_abs_min": 25.0, "share_over_5_min": 0.03}
    row = {"workload": "townscape", "date": "2026-03-21", "sun_hours": 12.2, "sampled_s_per_mpt": 1.5,
           "sampled_cpu_s_per_mpt": 2.5, "rays_per_point": 26.0, "plain_s_per_mpt": 300.0, "speedup": 200.0,
           "median_abs_min": 0.0, "mean_abs_min": 0.8, "p95_abs_min": 7.0, "max_abs_min": 51.0,
           "share_over_5_min": 0.06, "grid_sweep": [sweep]}
    _result(tmp_path, "sunhours", {"points": 1000, "subset": 100, "step_min": 1.0, "grid_min": 32.0,
                                   "workloads": [row]})
    text = tables.RENDERERS["sunhours"](tmp_path)
    assert "| townscape | 2026-03-21 | 12.2 | 1.50 | 2.50 | 26.0 | 300.0 | 200.0× |" in text
    assert "| townscape | 2026-03-21 | 16 min | 47.0 |" in text and "3.00%" in text
    assert "bench/results/sunhours.json" in text
