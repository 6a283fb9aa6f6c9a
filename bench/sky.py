"""Sky split speed: time to build 471 (the paper's count) and 5,000 adaptive
elements, and the fixed Tregenza / Reinhart MF:4 splits, for an overcast and
a clear sky; how close each adaptive count is to its target and the
element-sum error of the horizontal illuminance. Each time is the best of
REPEATS calls. Writes bench/results/sky.json.

Run: python bench/sky.py
"""
from __future__ import annotations

import argparse

import numpy as np

from _common import best_time, machine, write_result
from skypoint.sky import make_sky, make_sun, split_sky

REPEATS = 5


def main() -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    info = machine(gl=False)
    skies = {
        "CIE 1 overcast": make_sky(1, zenith_luminance=4000.0),
        "CIE 12 clear, sun 40 deg": make_sky(12, horizontal_illuminance=15000.0,
                                             sun=make_sun(40.0, 150.0, 75000.0)),
    }
    t, _ = best_time(lambda: make_sky(12, horizontal_illuminance=15000.0, sun=make_sun(40.0, 150.0, 75000.0)),
                     REPEATS)
    print(f"make_sky (hemisphere quadrature for the scale): {t * 1e3:.1f} ms")
    results = {"make_sky_ms": t * 1e3, "repeats": REPEATS, "splits": []}
    print(f"{'sky':28s} {'split':>14s} {'elements':>9s} {'time':>9s} {'Eh rel. err':>12s}")
    for name, sky in skies.items():
        for label, kwargs in [("adaptive 471", {"elements": 471}), ("adaptive 5000", {"elements": 5000}),
                              ("tregenza", {"method": "tregenza"}), ("reinhart:4", {"method": "reinhart:4"})]:
            t, e = best_time(lambda: split_sky(sky, **kwargs), REPEATS)
            eh = float(np.sum(e.energy * e.directions[:, 2]))
            err = eh / sky.horizontal_illuminance - 1
            print(f"{name:28s} {label:>14s} {len(e):9d} {t * 1e3:7.1f} ms {err:12.1e}")
            results["splits"].append({"sky": name, "split": label, "elements": len(e), "ms": t * 1e3,
                                      "horizontal_rel_err": err})
    write_result("sky", results, machine_info=info)


if __name__ == "__main__":
    main()
