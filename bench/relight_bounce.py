"""Relighting with interreflection against relighting without, in the same
run, on the townscape sample (a short path at a low resolution, so it runs
in a few minutes on two cores).

Acquire the points (preprocess without a sky), store their sky visibility
without gathers, then the bounce gathers for one bounce (their seconds and
stored bytes apart), then relight under three skies with 0 and 1 bounces
(seconds per million points) and colour directly with one bounce under the
first sky: its seconds and the relit indirect_lux against its own (mean
|dE| over mean E, p95 of the per-point |dE|/E).

    python bench/relight_bounce.py [--frames F] [--resolution W H]

Writes bench/results/relight_bounce.json.
"""
from __future__ import annotations

import argparse
import base64
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _common import machine, write_result

#: (CIE type, sun altitude, azimuth, DNI lux): overcast, a low morning sun, a high afternoon one.
SKIES = ((1, 30.0, 180.0, 0.0), (12, 15.0, 100.0, 60000.0), (12, 55.0, 230.0, 60000.0))


def _sky(t, alt, az, dni):
    from skypoint.sky import make_sky
    from skypoint.sky.model import make_sun

    return make_sky(t, horizontal_illuminance=12000.0, sun=make_sun(alt, az, dni) if dni > 0 else None)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--resolution", type=int, nargs=2, default=(256, 160))
    args = ap.parse_args(argv)
    info = machine()
    from skypoint.db import open_database
    from skypoint.light.rays import ray_caster
    from skypoint.light.sky_basis import COLUMN
    from skypoint.preprocess import preprocess
    from skypoint.preprocess.bounce_store import DATA_KEY, store_gathers
    from skypoint.preprocess.colour import colour_database
    from skypoint.preprocess.relight import relight_database
    from skypoint.preprocess.visibility import compute_visibility, require_visibility
    from skypoint.samples.townscape import townscape_sample

    s = townscape_sample(0)
    step = max(1, s.path.n_frames // args.frames)
    p = dataclasses.replace(s.path, eyes=s.path.eyes[::step][:args.frames],
                            targets=s.path.targets[::step][:args.frames], resolution=tuple(args.resolution))
    out: dict = {"sample": "townscape", "frames": args.frames, "resolution": list(args.resolution)}
    with tempfile.TemporaryDirectory() as tmp:
        db_path = Path(tmp) / "t.db"
        preprocess(s.scene, p, db_path)
        with open_database(db_path, "w") as db:
            n = out["points"] = db.n_points
            t0 = time.perf_counter()
            compute_visibility(db, s.scene, bounces=0)
            out["visibility_s"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            store_gathers(db, s.scene, require_visibility(db), 1)
            out["gathers_s"] = time.perf_counter() - t0
            sky_bytes = db._q("SELECT SUM(LENGTH(data)) FROM chunk_columns WHERE name = ?", (COLUMN,))[0][0]
            out["visibility_bytes_per_point"] = sky_bytes / n
            out["gathers_bytes_per_point"] = len(base64.b64decode(db.meta(DATA_KEY))) / n
            print(f"townscape: {n} points; visibility {out['visibility_s']:.1f} s ({sky_bytes / n:.0f} B a point), "
                  f"bounce gathers {out['gathers_s']:.1f} s ({out['gathers_bytes_per_point']:.1f} B a point)", flush=True)
            rays = ray_caster(s.scene)
            for b in (0, 1):                                # compile the kernels once, untimed
                relight_database(db, _sky(5, 40.0, 150.0, 50000.0), "", scene=s.scene, rays=rays, bounces=b)
            rows = []
            for spec in SKIES:
                sky = _sky(*spec)
                row = {"type": spec[0], "sun_altitude": spec[1], "sun_azimuth": spec[2], "dni": spec[3]}
                for b in (0, 1):
                    rep = relight_database(db, sky, "", scene=s.scene, rays=rays, bounces=b)
                    row[f"relight_b{b}_s_per_mpt"] = sum(rep.seconds.values()) / n * 1e6
                    row[f"relight_b{b}_bounce_s_per_mpt"] = rep.seconds["bounce"] / n * 1e6
                rows.append(row)
                print(f"  type {row['type']:2d} sun {row['sun_altitude']:4.0f}/{row['sun_azimuth']:3.0f}: relight "
                      f"{row['relight_b0_s_per_mpt']:.2f} s/Mpt without bounces, {row['relight_b1_s_per_mpt']:.2f} "
                      f"s/Mpt with one", flush=True)
            sky = _sky(*SKIES[1])
            t0 = time.perf_counter()
            direct = colour_database(db, s.scene, sky, "", lod=False, bounces=1)
            out["direct_b1_s_per_mpt"] = (time.perf_counter() - t0) / n * 1e6
            relit = relight_database(db, sky, "", scene=s.scene, rays=rays, bounces=1)
            want = db.read(["indirect_lux"], colouring=direct.key)["indirect_lux"].astype(np.float64)
            got = db.read(["indirect_lux"], colouring=relit.key)["indirect_lux"].astype(np.float64)
            out["indirect_mean_rel"] = float(np.abs(got - want).mean() / want.mean())
            out["indirect_p95_rel"] = float(np.percentile(np.abs(got - want) / np.maximum(want, 1e-3 * want.mean()),
                                                          95))
            out["skies"] = rows
            print(f"  direct colouring with one bounce {out['direct_b1_s_per_mpt']:.1f} s/Mpt; relit indirect_lux "
                  f"against it: mean |dE|/E {out['indirect_mean_rel'] * 100:.2f} %, p95 "
                  f"{out['indirect_p95_rel'] * 100:.2f} %", flush=True)
    write_result("relight_bounce", out, argv if argv is not None else sys.argv[1:], machine_info=info)


if __name__ == "__main__":
    main()
