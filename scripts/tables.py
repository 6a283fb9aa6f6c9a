"""Fill the generated tables of README.md and docs/*.md from bench/results/*.json.

A block

    <!-- BEGIN GENERATED: NAME -->
    ...
    <!-- END GENERATED: NAME -->

is rewritten with NAME's table (RENDERERS), which ends with a line naming its
results file(s), machine and date. A block whose results file is missing says
which bench script makes it.

    python scripts/tables.py [--check] [--root DIR] [--results DIR] [FILE.md ...]

--check writes nothing and exits 1 when a file would change (CI); an unknown
block name, or a BEGIN without its END, exits 2 naming the file and the block.
"""
from __future__ import annotations

import argparse
import json
import math
import re
import statistics
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

BEGIN = re.compile(r"<!-- BEGIN GENERATED: ([\w.-]+) -->")
END = re.compile(r"<!-- END GENERATED: ([\w.-]+) -->")

#: The command that makes each results file (the hint of a missing one).
COMMANDS = {"paper-boxes": "python bench/paper.py",
            "paper-denhaag": "python bench/paper.py --name denhaag --scene ... --path city_path.json",
            "heldout": "python bench/illuminance.py --heldout-only"}


class TablesError(Exception):
    """A markdown file's generated blocks cannot be filled (unknown name, unclosed block)."""


# --- results files ----------------------------------------------------------------------------------------------

def command_for(name: str) -> str:
    """The bench command that writes bench/results/<name>.json."""
    return COMMANDS.get(name, f"python bench/{name.replace('-', '_')}.py")


def load(results_dir: Path, name: str) -> dict | None:
    """The parsed results_dir/<name>.json, None when there is none."""
    path = Path(results_dir) / f"{name}.json"
    if not path.exists():
        return None
    return json.loads(path.read_text())


def missing(name: str) -> str:
    return f"(no results yet: run {command_for(name)})\n"


def machine_text(m: dict) -> str:
    """'cpu, N cores, GL renderer, load L' of a results file's machine (the load at the start)."""
    parts = [str(m.get("cpu", "unknown cpu")), f"{m.get('cores', '?')} cores"]
    if m.get("gl"):
        parts.append(str(m["gl"]))
    if isinstance(m.get("load_average"), (int, float)):
        parts.append(f"load {m['load_average']:.1f}")
    return ", ".join(parts)


def source_line(*docs: dict, compact: bool = False) -> str:
    """The table's last line: each results file with its command, machine and date
    (compact: the file, its cpu and date only; the command and the rest are in the file)."""
    if compact:                                 # files of one cpu and day grouped: "a, b (cpu, day)"
        groups: dict[tuple[str, str], list[str]] = {}
        for doc in docs:
            where = (doc.get("machine", {}).get("cpu", "?"), str(doc.get("date", "?"))[:10])
            groups.setdefault(where, []).append(f"[{doc['name']}](bench/results/{doc['name']}.json)")
        return "from " + "; ".join(f"{', '.join(names)} ({cpu}, {day})" for (cpu, day), names in groups.items()) + "\n"
    parts = []
    for doc in docs:
        date = str(doc.get("date", "?"))[:16].replace("T", " ")
        parts.append(f"bench/results/{doc['name']}.json (`{doc.get('command', '?')}`), "
                     f"{machine_text(doc.get('machine', {}))}, {date} UTC")
    return "from " + ";\n".join(parts) + "\n"      # one line a file (one paragraph when rendered)


# --- formatting -------------------------------------------------------------------------------------------------

#: Keys whose fractions print as percentages.
PERCENT = re.compile(r"(rel_err|rel_error|rel_diff|_err$|agreement|agree$|holes|share|coverage_changed)")


def fmt(value, key: str = "") -> str:
    """One cell: integers with thousands separators, fractions under PERCENT keys
    as %, other floats to a sensible precision; None and NaN as a dash."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return f"{value:,}"
    if isinstance(value, float):
        if PERCENT.search(key) and abs(value) <= 1.0:
            return f"{value:.2%}" if abs(value) >= 1e-4 or value == 0 else f"{value * 100:.1e} %"
        a = abs(value)
        if a >= 1000:
            return f"{value:,.0f}"
        if a >= 10:
            return f"{value:.1f}"
        if a >= 0.01 or a == 0:
            return f"{value:.2f}"
        return f"{value:.2g}"
    if isinstance(value, list):
        return ", ".join(fmt(v, key) for v in value)
    return str(value).replace("|", "\\|")


def table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _is_scalar(v) -> bool:
    return v is None or isinstance(v, (int, float, str, bool))


def _flat(d: dict, prefix: str = "") -> list[tuple[str, object]]:
    """(dotted key, value) of d's scalars and short scalar lists, nested dicts flattened."""
    out = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out += _flat(v, key + ".")
        elif _is_scalar(v) or (isinstance(v, list) and len(v) <= 8 and all(_is_scalar(x) for x in v)):
            out.append((key, v))
    return out


def _records(rows: list[dict]) -> str:
    """A table of a list of dicts: one column per scalar key (nested dicts flattened)."""
    flat = [dict(_flat(r)) for r in rows]
    keys = list(dict.fromkeys(k for r in flat for k in r))
    return table(keys, [[fmt(r.get(k), k) for k in keys] for r in flat])


def generic(results: dict) -> str:
    """A figure/value table of results' scalars, then a table per list of dicts in it."""
    parts = []
    scalars = _flat({k: v for k, v in results.items() if not isinstance(v, list) or len(v) <= 8
                     and all(_is_scalar(x) for x in v)})
    if scalars:
        parts.append(table(["figure", "value"], [[k, fmt(v, k)] for k, v in scalars]))

    def lists(d: dict, prefix: str = ""):
        for k, v in d.items():
            if isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
                yield prefix + k, v
            elif isinstance(v, dict):
                yield from lists(v, f"{prefix}{k}.")

    for key, rows in lists(results):
        parts.append(f"{key}:\n\n" + _records(rows))
    return "\n".join(parts)


def _doc_renderer(name: str, body):
    """A renderer of one results file: body(results) -> markdown, then the source line."""
    def render(results_dir: Path) -> str:
        doc = load(results_dir, name)
        if doc is None:
            return missing(name)
        return body(doc["results"]).rstrip("\n") + "\n\n" + source_line(doc)
    render.__doc__ = f"bench/results/{name}.json as markdown."
    return render


# --- the tables -------------------------------------------------------------------------------------------------

def _paper_layout():
    """bench/paper.py's (ROWS, PAPER): the rows of its results table and the paper's figures."""
    bench = REPO / "bench"
    if str(bench) not in sys.path:
        sys.path.insert(0, str(bench))      # paper.py imports bench/_common.py beside it
    import paper

    return paper.ROWS, paper.PAPER


def paper_body(results: dict) -> str:
    rows_spec, paper = _paper_layout()
    rows = []
    for key, label, f in rows_spec:
        v = results.get(key)
        if not isinstance(v, (int, float)) or not math.isfinite(v):
            continue
        p = paper.get(key)
        rows.append([label, f.format(p) if p is not None else "—", f.format(v)])
    w = results.get("workload", {})
    head = (f"{w.get('triangles', 0):,} triangles, {w.get('frames', '?')} frames at {w.get('resolution', '?')}, "
            f"{w.get('elements', '?')} sky elements" + (" (smoke run)" if results.get("smoke") else "") + ".\n\n")
    return head + table(["", "paper §5", "skypoint"], rows)


def illuminance_body(r: dict) -> str:
    parts = []
    w = r.get("workload", {})
    parts.append(f"{w.get('points', 0):,} points on {w.get('triangles', 0):,} triangles, "
                 f"{w.get('elements', '?')} sky elements.\n")
    rows = [[b, fmt(x["lod_off_s"]), fmt(x["lod_on_s"]), fmt(x["speedup"]) + "×", fmt(x["rel_error_mean"], "rel_err"),
             fmt(x["d8_mean"]), fmt(x["mpoint_elements_per_s"]), str(x.get("residual", ""))]
            for b, x in r.get("backends", {}).items()]
    if rows:
        parts.append(table(["backend", "LOD off (s)", "LOD on (s)", "speed-up", "LOD mean \\|ΔE\\|/E",
                            "LOD mean 8-bit diff", "M point-elements/s", "residual"], rows))
    if "backend_agreement" in r:
        a = r["backend_agreement"]
        parts.append(table(["backends", "sky \\|Δ\\|/E median", "sky \\|Δ\\|/E p95", "sun lit/shadowed agree",
                            "time ratio (LOD off)"],
                           [[" vs ".join(a["backends"]), fmt(a["sky_rel_diff_median"], "rel_diff"),
                             fmt(a["sky_rel_diff_p95"], "rel_diff"), fmt(a["sun_agreement"], "agreement"),
                             fmt(a["time_ratio_lod_off"])]]))
    if "reference" in r:
        ref = r["reference"]
        keys = [k for k in ref if k not in ("points", "lod_on_residual")]
        parts.append(f"Mean \\|ΔE\\|/E of sky lux against 16 rays per element on {ref['points']:,} points:\n\n"
                     + table(keys, [[fmt(ref[k], "rel_err") for k in keys]]))
    if r.get("pooled"):
        parts.append("Pooled residual (raycast):\n\n" + _records(r["pooled"]))
    if r.get("mu_sweep"):
        sw = r["mu_sweep"]
        parts.append(f"mu sweep of the sampled residual (raycast, every {sw['step']}th point; mu = fraction × the "
                     f"exposure white, {fmt(sw['white_lux'])} lux):\n\n" + _records(sw["rows"]))
    return "\n".join(parts)


def radiance_body(r: dict) -> str:
    """bench/illuminance.py --heldout: error against Radiance by backend, sky and cause; the sun; time."""
    w = r.get("workload", {})
    labels = w.get("labels", {})
    named = ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in labels.items())
    parts = [f"{w.get('boxes', '?')} random boxes ({w.get('triangles', 0):,} triangles), {w.get('points', 0):,} points"
             f" ({named}), "
             f"{w.get('elements', '?')} sky elements; Radiance -ad {w.get('radiance_ad', '?')}. "
             "\\|ΔE\\|/E of the sky, median / p95:\n"]
    configs = r.get("configs", {})
    causes = ["all"] + [c for c in ("ground", "wall", "roof", "shadow_edge", "near_geometry") if c in labels]
    rows = []
    for name, c in configs.items():
        for sky in ("overcast", "clear"):
            x = c.get(sky)
            if not x:
                continue
            t = x["by_cause"]
            rows.append([name, sky, fmt(x["seconds"])]
                        + [f"{t[k]['median']:.2%} / {t[k]['p95']:.1%}" if k in t else "—" for k in causes])
    parts.append(table(["backend", "sky", "seconds"] + [k.replace("_", " ") for k in causes], rows))
    sun = [[name, fmt(c["sun_disagreement"]["all"], "agreement")]
           + [fmt(c["sun_disagreement"].get(k), "agreement") for k in ("shadow_edge", "grazing", "near_geometry")]
           for name, c in configs.items() if "sun_disagreement" in c]
    if sun:
        parts.append("Sun lit/shadow disagreement with exact rays (share of points; within 0.5° of a shadow edge, "
                     "grazing: cos < 0.2, near geometry):\n\n"
                     + table(["backend", "all", "shadow edge", "grazing", "near geometry"], sun))
    return "\n".join(parts)


def still_body(r: dict) -> str:
    rows = [["every element", fmt(r["still_full_s"]), "1.00×", "0", "0"],
            ["LOD per polygon (the paper's)", fmt(r["still_lod_s"]), fmt(r["still_speedup"]) + "×",
             fmt(r["still_mean_diff_8bit"]), fmt(r["still_max_diff_8bit"])],
            ["LOD per pixel", fmt(r["still_pixel_lod_s"]), fmt(r["still_pixel_speedup"]) + "×",
             fmt(r["still_pixel_mean_diff_8bit"]), "—"]]
    if "still_pool_lod_s" in r:
        p = r["still_pool"]
        default = " (`render`'s default)" if "pooled" in str(r.get("render_default_lod", "")) else ""
        rows.append([f"LOD per pixel, residual pooled {p}×{p}{default}", fmt(r["still_pool_lod_s"]),
                     fmt(r["still_pool_speedup"]) + "×", fmt(r["still_pool_mean_diff_8bit"]),
                     fmt(r["still_pool_max_diff_8bit"])])
    head = (f"{r.get('triangles', 0):,} triangles, {r.get('elements', '?')} sky elements, frame "
            f"{r.get('still_frame', '?')}, backend {r.get('backend', '?')}; fastest of {r.get('still_repeat', 1)} "
            "renders each.\n\n")
    return head + table(["still image", "seconds", "speed-up", "mean 8-bit diff", "max 8-bit diff"], rows)


def playback_body(r: dict) -> str:
    rows = []
    for name, x in r.items():
        if not isinstance(x, dict) or "fps" not in x:
            continue
        rows.append([name, f"{x['points']:,}", str(x.get("method", "?")), fmt(x["fps"]), fmt(x.get("compute_fps")),
                     fmt(x.get("cpu_fps")), fmt(x.get("gl_points_fps")), fmt(x.get("ratio")) + "×",
                     fmt(x.get("export_seconds"))])
    return table(["points", "count", "play's method", "fps", "compute fps", "cpu fps", "naive GL_POINTS fps",
                  "ratio", "export 30 frames (s)"], rows)


def preprocess_body(r: dict) -> str:
    rows = [[f"{x['points']:,}", fmt(x["acquire_s"]), fmt(x.get("colour_s")), fmt(x["preprocess_s"]),
             fmt(x["file_bytes_per_point"]), fmt(x["peak_rss_mib"])] for x in r.get("runs", [])]
    return (f"{r.get('workload', '?')}, backend {r.get('backend', '?')}.\n\n"
            + table(["points", "acquisition (s)", "colouring (s)", "whole (s)", "file bytes/point", "peak RSS (MiB)"],
                    rows))


def _worst(rows: list[dict], key: str) -> str:
    """The largest of rows' `key` as a percentage (a dash when none has it)."""
    values = [q[key] for q in rows if isinstance(q.get(key), (int, float))]
    return fmt(max(values), "rel_err") if values else "—"


def relight_body(r: dict) -> str:
    """bench/relight.py: relit against direct light per sample and CIE type, recolouring, the kernel, the sweep."""
    parts = [f"{r.get('frames', '?')} frames at {r.get('resolution', '?')} per sample; reference: "
             f"{r.get('reference', '?')} on {r.get('reference_points', '?')} random points.\n"]
    rows = []
    for name, x in r.get("samples", {}).items():
        by_type: dict = {}
        for row in x.get("skies", []):
            by_type.setdefault(row["type"], []).append(row)
        for t, rs in by_type.items():
            rows.append([name, str(t), fmt(max(q["mean_rel"] for q in rs), "rel_err"),
                         fmt(max(q["p95_rel"] for q in rs), "rel_err"),
                         fmt(max(abs(q["bias_rel"]) for q in rs), "rel_err"),
                         fmt(max(q["lit_disagreement"] for q in rs), "rel_err"),
                         _worst(rs, "truth_mean_rel"), _worst(rs, "direct_truth_mean_rel"),
                         fmt(float(statistics.median([q["relight_s_per_mpt"] for q in rs]))),
                         fmt(float(statistics.median([q["kernel_s_per_mpt"] for q in rs])))])
    parts.append(table(["sample", "CIE type", "mean \\|ΔE\\|/E (worst of 3 suns)", "p95 \\|ΔE\\|/E",
                        "\\|bias\\|", "sun lit/shadow disagreement", "relit vs converged rays",
                        "direct vs converged rays", "relight s / M points",
                        "of which kernel"], rows))
    rows = []
    for name, x in r.get("samples", {}).items():
        rc = x.get("recolour", {})
        rows.append([name, f"{x.get('points', 0):,}", f"{x.get('cells')} × {x.get('bits')} bits",
                     fmt(x.get("bytes_per_point")), fmt(x.get("stored_bytes_per_point")),
                     fmt(x.get("visibility_us_per_point")), fmt(rc.get("s_per_mpt")),
                     fmt(rc.get("mean_rel"), "rel_err"), fmt(rc.get("speedup")) + "×"])
    parts.append(table(["sample", "points", "basis", "bytes / point", "on disk", "visibility µs / point",
                        "recolour s / M points", "recolour mean \\|ΔE\\|/E", "relight speed-up"], rows))
    if "kernel" in r:
        parts.append(f"Relight kernel alone: {fmt(r['kernel']['s_per_mpt'])} s per million points.\n")
    if r.get("sweep"):
        parts.append("Cells, bits and rays per cell: mean \\|ΔE\\|/E against converged rays on townscape points, "
                     "type 1 under a 40° sun, types 12 and 15 under a 15° sun:\n\n"
                     + table(["cells", "bits", "rays a cell", "bytes / point", "type 1", "type 12", "type 15",
                              "visibility µs / point"],
                             [[fmt(w.get("cells")), fmt(w.get("bits")), fmt(w.get("rays")), fmt(w.get("bytes_per_point")),
                               fmt(w.get("type1_mean_rel"), "rel_err"), fmt(w.get("type12_mean_rel"), "rel_err"),
                               fmt(w.get("type15_mean_rel"), "rel_err"), fmt(w.get("visibility_us_per_point"))]
                              for w in r["sweep"]]))
    return "\n".join(parts)


def sunhours_body(r: dict) -> str:
    """bench/sunhours.py: the sampled count's speed and error per workload and day, then the grid sweep."""
    rows, sweep = [], []
    for x in r.get("workloads", []):
        rows.append([x["workload"], x["date"], fmt(x["sun_hours"]), fmt(x["sampled_s_per_mpt"]),
                     fmt(x["sampled_cpu_s_per_mpt"]), fmt(x["rays_per_point"]), fmt(x["plain_s_per_mpt"]),
                     fmt(x["speedup"]) + "×", fmt(x["median_abs_min"]), fmt(x["mean_abs_min"]),
                     fmt(x["p95_abs_min"]), fmt(x["max_abs_min"]), fmt(x["share_over_5_min"], "share")])
        for g in x.get("grid_sweep", []):
            sweep.append([x["workload"], x["date"], fmt(g["grid_min"]) + " min", fmt(g["rays_per_point"]),
                          fmt(g["s_per_mpt"]), fmt(g["mean_abs_min"]), fmt(g["p95_abs_min"]), fmt(g["max_abs_min"]),
                          fmt(g["share_over_5_min"], "share")])
    head = (f"{fmt(r.get('points'))} points a workload, {fmt(r.get('step_min'))} min steps, shadow grid "
            f"{fmt(r.get('grid_min'))} min; the plain count (a ray every minute) and the errors on "
            f"{fmt(r.get('subset'))} of them.\n\n")
    return (head + table(["workload", "day", "sun (h)", "sampled s/Mpt", "CPU s/Mpt", "rays/point", "plain s/Mpt",
                          "speed-up", "median \\|Δ\\| (min)", "mean \\|Δ\\|", "p95 \\|Δ\\|", "max \\|Δ\\|", "points > 5 min"], rows)
            + "\nThe shadow grid's trade, on the subset:\n\n"
            + table(["workload", "day", "grid", "rays/point", "s/Mpt", "mean \\|Δ\\| (min)", "p95 \\|Δ\\|", "max \\|Δ\\|",
                     "points > 5 min"], sweep))


def scale_stream_body(r: dict) -> str:
    """bench/scale.py's "stream" part: play --benchmark and export, streamed
    (the default budget) against the whole-database renderer (--memory all)."""
    x = r.get("stream")
    if x is None:
        return "(no streaming results yet: run python bench/scale.py)\n"
    rows = []
    for label, name in (("play --benchmark, streamed", "play_stream"), ("play --benchmark, whole database",
                                                                       "play_whole"),
                        ("export, streamed", "export_stream"), ("export, whole database", "export_whole")):
        y = x.get(name)
        if y is None:
            continue
        rows.append([label, fmt(y["peak_rss_mb"]), fmt(y.get("fps")), fmt(y.get("first_frame_s")), fmt(y["wall_s"])])
    st = x.get("play_stream", {}).get("stream", {})
    head = (f"{x['points']:,} points, {x['frames']} frames at {x['resolution'][0]}x{x['resolution'][1]}, "
            f"method {x.get('method', '?')}, budget {x['budget_bytes'] / 2**20:,.0f} MiB; export: frames "
            f"{x.get('export_frames', 'all')}. Streamed / whole fps: {fmt(x.get('fps_ratio'))} in separate runs, "
            f"{fmt(x.get('interleaved', {}).get('ratio'))} frame about frame in one process; resident points at "
            f"most {st.get('peak_resident_bytes', 0) / 2**20:,.0f} MiB; {st.get('read', '?')} chunk reads of "
            f"{st.get('chunks', '?')} chunks, {st.get('evicted', '?')} evicted; `skypoint info` "
            f"{fmt(x.get('info_s'))} s.\n\n")
    return head + table(["run", "peak RSS (MB)", "fps", "first frame (s)", "wall (s)"], rows)


def scale_workers_body(r: dict) -> str:
    """bench/scale_workers.py: one row per colouring run, per-task seconds as mean / p95."""
    rows = []
    base = r.get("colour_s") or 0.0
    for x in r.get("runs", []):
        label = "1 process" if x.get("workers") is None else f"LocalCluster, {x['workers']} " + (
            "worker" if x["workers"] == 1 else "workers")
        per = [f"{fmt(x[k]['mean'])} / {fmt(x[k]['p95'])}" for k in ("compute", "read", "submit", "gather", "write")]
        rows.append([label, fmt(x["wall_s"]), fmt(base / x["wall_s"]) + "×" if x["wall_s"] else "—", str(x["tasks"]),
                     *per, fmt(x.get("cluster_start_s")) if x.get("workers") else "—",
                     "—" if x.get("workers") is None else ("yes" if x.get("bitwise_equal") else "NO")])
    head = (f"{r.get('workload', '?')}: {r.get('points', 0):,} points; acquisition {fmt(r.get('acquire_s'))} s, "
            f"colouring in one process {fmt(base)} s: acquisition is {fmt(100 * r.get('acquire_share', 0))} % of "
            f"the preprocess. Per task (s, mean / p95): compute on the worker; read, submit, gather and write in "
            f"the writer, whose serial share ({fmt(r.get('writer_serial_s_per_task'))} s a task) keeps up with "
            f"about {round(r.get('writer_bound_workers') or 0)} workers of that speed.\n\n")
    return head + table(["colouring", "wall (s)", "speed-up", "tasks", "compute", "read", "submit", "gather", "write",
                         "cluster start (s)", "colours bitwise equal"], rows)


def bounce_body(r: dict) -> str:
    t = r.get("timing", {})
    rows = [[str(x["bounces"]), fmt(x["seconds"]), fmt(x["s_per_mpoint"]), fmt(x["vs_direct"]) + "×"]
            for x in t.get("rows", [])]
    parts = [f"Colouring the townscape's {t.get('points', 0):,} database points (each bounce count its own "
             "colouring, interleaved in one run, the best of its repeats):\n\n"
             + table(["bounces", "seconds", "s per million points", "vs direct only"], rows)]
    if "sensor_gather_s_per_mpoint" in t:
        parts.append(f"Sensor points (`illuminance`: each gathers its own rays), 1 bounce: "
                     f"{fmt(t['sensor_gather_s_per_mpoint'])} s per million points "
                     f"({t.get('sensor_points', 0):,} points).\n")
    acc = [[x["scene"], str(x["gather_rays"]), x["method"], fmt(x["median"], "rel_err"), fmt(x["p95"], "rel_err"),
            fmt(x["mean"], "rel_err"), fmt(x["direct_median"], "rel_err"), fmt(x["direct_p95"], "rel_err"),
            str(x["points"])] for x in r.get("radiance", [])]
    if acc:
        parts.append("Total light (sky + sun + 1 bounce) against Radiance with the same grey albedos:\n\n"
                     + table(["scene", "gather rays", "gathered at", "median \\|ΔE\\|/E", "p95", "mean ΔE/E",
                              "direct only: median", "direct only: p95", "points"], acc))
    return "\n".join(parts)


def summary(results_dir: Path) -> str:
    """The README's accuracy-and-speed table: the headline figures of whichever results files exist."""
    docs, rows = {}, []

    def get(name: str):
        if name not in docs:
            docs[name] = load(results_dir, name)
        return docs[name]

    def row(label: str, value: str, name: str) -> None:
        rows.append([label, value, f"`{name}`"])

    ill = get("illuminance")
    held = get("heldout")
    gpu = held["results"]["configs"].get("gpu") if held else None
    if gpu:
        # the shadow maps against Radiance on the held-out boxes: what `auto` gives on a GPU
        row("gpu vs Radiance (held-out boxes): median / p95, overcast; clear",
            "; ".join(f"{gpu[k]['by_cause']['all']['median']:.1%} / {gpu[k]['by_cause']['all']['p95']:.1%}"
                      for k in ("overcast", "clear")),
            "heldout")
    elif ill and ill["results"].get("backend_agreement"):
        a = ill["results"]["backend_agreement"]
        row(f"sky illuminance, {' vs '.join(a['backends'])}: \\|Δ\\|/E median / p95",
            f"{fmt(a['sky_rel_diff_median'], 'rel_diff')} / {fmt(a['sky_rel_diff_p95'], 'rel_diff')}", "illuminance")
    if ill:
        ref = ill["results"].get("reference")
        if ref:
            row("sky illuminance from a converged reference, LOD off / LOD on (mean \\|ΔE\\|/E)",
                f"{fmt(ref['lod_off'], 'rel_err')} / {fmt(ref['lod_on'], 'rel_err')}", "illuminance")
    for city in ("boxes", "denhaag"):
        doc = get(f"paper-{city}")
        if not doc:
            continue
        r = doc["results"]
        row(f"{city}: point playback, database vs naive GL_POINTS (fps)",
            f"{fmt(r['playback_fps'])} vs {fmt(r['playback_naive_fps'])} ({fmt(r['playback_ratio'])}×)",
            f"paper-{city}")
        row(f"{city}: preprocess, {r['points']:,} points (s)",
            f"{fmt(r['preprocess_s'])} (acquisition {fmt(r['acquire_s'])}, colouring {fmt(r['colour_s'])})",
            f"paper-{city}")
        row(f"{city}: colouring LOD speed-up, mean \\|ΔE\\|/E (sky + sun)",
            f"{fmt(r['colour_lod_speedup'])}×, {fmt(r['colour_lod_mean_rel_err'], 'rel_err')}", f"paper-{city}")
    # the still figures of the paper run beside its other figures; bench/still.py's when there is none
    for name in ("paper-boxes", "still"):
        doc = get(name)
        if doc and "still_pool_speedup" in doc["results"]:
            r = doc["results"]
            row("still image LOD speed-up (per pixel, pooled), mean / max 8-bit difference",
                f"{fmt(r['still_pool_speedup'])}×, {fmt(r['still_pool_mean_diff_8bit'])} / "
                f"{r['still_pool_max_diff_8bit']}", name)
            break
    fid = get("fidelity")
    if fid:
        m = fid["results"]["mean"]
        row("point playback against a direct render: mean 8-bit difference, holes",
            f"{fmt(m['mean_diff_8bit'])}, {fmt(m['holes'], 'holes')}", "fidelity")
    if not rows:
        return "(no results yet: run the bench scripts, e.g. python bench/paper.py)\n"
    used = [docs[n] for n in dict.fromkeys(r[2].strip("`") for r in rows)]
    return table(["", "figure", "results"], rows) + "\n" + source_line(*used, compact=True)


def layers(results_dir: Path) -> str:
    """docs/architecture.md's table of the package tiers, from the import-linter
    layers contract in pyproject.toml (the contract CI checks), top first."""
    import tomllib

    config = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["importlinter"]
    contract = next(c for c in config["contracts"] if c.get("type") == "layers")
    rows = [["1 (top)", "`cli` (the folder `cli/`, checked by scripts/lint.sh)"]]
    for i, layer in enumerate(contract["layers"], start=2):
        names = [f"`{n.strip().removeprefix('skypoint.')}`" for n in layer.split("|")]
        rows.append([f"{i}" + (" (bottom)" if i == len(contract["layers"]) + 1 else ""), " \\| ".join(names)])
    return table(["layer", "packages"], rows) + "\nfrom pyproject.toml's `[tool.importlinter]` layers contract\n"


#: NAME -> renderer(results_dir) -> markdown.
RENDERERS = {"summary": summary, "layers": layers,
             "paper-boxes": _doc_renderer("paper-boxes", paper_body),
             "paper-denhaag": _doc_renderer("paper-denhaag", paper_body),
             "illuminance": _doc_renderer("illuminance", illuminance_body),
             "still": _doc_renderer("still", still_body),
             "heldout": _doc_renderer("heldout", radiance_body),
             "playback": _doc_renderer("playback", playback_body),
             "preprocess": _doc_renderer("preprocess", preprocess_body),
             "preprocess-city": _doc_renderer("preprocess-city", preprocess_body),
             "relight": _doc_renderer("relight", relight_body),
             "sunhours": _doc_renderer("sunhours", sunhours_body),
             "scale_workers": _doc_renderer("scale_workers", scale_workers_body),
             "bounce": _doc_renderer("bounce", bounce_body),
             "scale-stream": _doc_renderer("scale", scale_stream_body)}
for _name in ("scene-load", "sky", "lod-points", "fidelity", "point-lod", "lod-pooled", "lod-estimators",
              "open-memory", "city-path", "playback-ab"):
    RENDERERS[_name] = _doc_renderer(_name, generic)


# --- filling files ----------------------------------------------------------------------------------------------

def fill(text: str, results_dir: Path, where: str = "<text>") -> str:
    """text with every generated block rewritten from results_dir. Raises
    TablesError naming `where` and the block for an unknown name or an
    unclosed block."""
    out, pos = [], 0
    while True:
        m = BEGIN.search(text, pos)
        if m is None:
            out.append(text[pos:])
            return "".join(out)
        name = m.group(1)
        end = END.search(text, m.end())
        if end is None or end.group(1) != name:
            raise TablesError(f"{where}: block {name!r} has no '<!-- END GENERATED: {name} -->'"
                              + ("" if end is None else f" (the next END is {end.group(1)!r})"))
        nxt = BEGIN.search(text, m.end())
        if nxt is not None and nxt.start() < end.start():
            raise TablesError(f"{where}: block {name!r} is not closed before block {nxt.group(1)!r}")
        if name not in RENDERERS:
            raise TablesError(f"{where}: unknown generated block {name!r} (known: {', '.join(RENDERERS)})")
        body = RENDERERS[name](Path(results_dir)).rstrip("\n")
        out.append(text[pos:m.end()] + "\n" + body + "\n")
        out.append(end.group(0))
        pos = end.end()


def markdown_files(root: Path) -> list[Path]:
    """root's README.md and docs/**/*.md, those that exist."""
    files = [root / "README.md"] if (root / "README.md").exists() else []
    if (root / "docs").is_dir():
        files += sorted((root / "docs").rglob("*.md"))
    return files


def run(root: Path = REPO, results_dir: Path | None = None, files: list[Path] | None = None,
        check: bool = False) -> list[Path]:
    """Fill files (default: markdown_files(root)) from results_dir (default
    root/bench/results); with check, write nothing. Returns the files that
    changed (or would)."""
    root = Path(root)
    results_dir = root / "bench" / "results" if results_dir is None else Path(results_dir)
    new = {}
    for f in markdown_files(root) if files is None else [Path(p) for p in files]:
        text = f.read_text()
        filled = fill(text, results_dir, str(f))       # every file filled before any is written
        if filled != text:
            new[f] = filled
    if not check:
        for f, text in new.items():
            f.write_text(text)
    return list(new)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", type=Path, help="markdown files (default: README.md and docs/**/*.md)")
    ap.add_argument("--root", type=Path, default=REPO, help="repository root (default: this checkout)")
    ap.add_argument("--results", type=Path, default=None, help="results folder (default: ROOT/bench/results)")
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 if a file would change")
    args = ap.parse_args(argv)
    try:
        changed = run(args.root, args.results, args.files or None, args.check)
    except TablesError as e:
        print(f"tables.py: {e}", file=sys.stderr)
        return 2
    for f in changed:
        print(f"{'would change' if args.check else 'rewrote'}: {f}")
    return 1 if args.check and changed else 0


if __name__ == "__main__":
    sys.exit(main())
