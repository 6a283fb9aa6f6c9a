"""`skypoint info DB [--json]`: what a point database holds."""
from __future__ import annotations

import json

import click


@click.command(name="info")
@click.argument("db_file", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print JSON (points, frames, frames_done, resolution, bounds, origin, crs, ...).")
def command(db_file: str, as_json: bool) -> None:
    """Summary of a point database."""
    from skypoint import defaults
    from skypoint.db import open_database

    with open_database(db_file, "r") as db:
        info = db.info()
    if as_json:
        click.echo(json.dumps(info, indent=2))
        return
    res = info["resolution"]
    lines = [f"{info['path']}: skypoint point database, schema {info['schema_version']}",
             f"  points:      {info['points']}",
             f"  frames:      {info['frames_done']} of {info['frames']} acquired"
             + (f" at {res[0]}x{res[1]}" if res else ""),
             f"  size:        {info['size_bytes'] / 1e6:.1f} MB"
             + (f" ({info['size_bytes'] / info['points']:.1f} B/point)" if info["points"] else "")]
    if info["bounds"]:
        lo, hi = info["bounds"]
        lines.append("  bounds:      " + " .. ".join("(" + ", ".join(f"{x:.1f}" for x in b) + ")" for b in (lo, hi)))
    lines.append("  origin:      (" + ", ".join(f"{x:.3f}" for x in info["origin"]) + ")"
                 + ("" if any(info["origin"]) else " (the scene lies near the origin)"))
    lines.append(f"  crs:         {info['crs'] or 'unknown (the scene files do not say)'}")
    lines.append(f"  scene:       {info['scene_fingerprint']} {' '.join(info['scene_sources'])}".rstrip())
    lines.append(f"  path:        {info['path_fingerprint']}")
    elong = info["surfel_max_elongation"]
    shape = "uncapped elongation" if elong >= defaults.DATABASE.legacy_elongation else f"at most {elong:g}:1 long"
    lines.append(f"  splats:      at most {info['max_splat_px']} px from a point's centre, {shape}")
    vis = info.get("sky_visibility")
    if vis is not None:
        b = vis["basis"]
        lines.append(f"  visibility:  {b.get('cells')} sky cells x {b.get('bits')} bits ({b.get('bytes_per_point')} B a "
                     f"point), {vis['points']} of {info['points']} points")
    if not info["colourings"]:
        lines.append("  colourings:  none")
    for c in info["colourings"]:
        state = "complete" if c["completed"] else f"incomplete ({c['points_coloured']} points)"
        lod = f"LOD mu={c['mu']:.4g}" if c["lod"] else "no LOD"
        lines.append(f"  colouring:   {c['key']}  {c['elements']} elements, {lod}, {c['backend']}, {state}")
    click.echo("\n".join(lines))
