"""`view`: inspect a point database with PyVista -- the points coloured by one
field (sky_lux, sun_lux, elements_used, frame, ...) with a scalar bar, and
the camera path as a line. Interactive, or offscreen to a PNG.

VTK's pip wheel renders offscreen through OSMesa/EGL where it was built with
them; where it was not (it needs an X display), run under Xvfb.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from skypoint.errors import InputError

#: Fields `view --by` accepts and whether they need a colouring.
FIELDS = {"sky_lux": True, "sun_lux": True, "indirect_lux": True, "lux": True, "elements_used": True, "frame": False,
          "nearest_distance": False, "footprint": False}


def load_view_data(db_path: str | Path, by: str, colouring: str | None = None) -> dict[str, np.ndarray]:
    """position (n, 3), the field's values (n,) and the path's eyes (F, 3)."""
    from skypoint.db import open_database
    from skypoint.errors import DatabaseError

    if by not in FIELDS:
        raise InputError(f"unknown field '{by}'; valid: {', '.join(FIELDS)}", "--by")
    with open_database(db_path, mode="r") as db:
        if db.n_points == 0:
            raise DatabaseError("the database has no points yet (run skypoint preprocess)", db_path)
        data = db.read(["position", by], colouring=colouring if FIELDS[by] else None)
        eyes = db.camera_path().eyes
    return {"position": data["position"], "values": np.asarray(data[by], np.float64), "eyes": eyes}


def show(data: dict[str, np.ndarray], by: str, screenshot: str | Path | None = None,
         window_size: tuple[int, int] = (1024, 768), point_size: float = 2.0) -> None:
    """Draw the points and the path; save `screenshot` offscreen, or open a window."""
    off = screenshot is not None
    if not off:
        check_display()
    import pyvista as pv

    from skypoint.errors import OutputError

    plotter = pv.Plotter(off_screen=off, window_size=list(window_size))
    cloud = pv.PolyData(np.asarray(data["position"], np.float64))
    cloud[by] = data["values"]
    plotter.add_mesh(cloud, scalars=by, point_size=point_size, render_points_as_spheres=False,
                     cmap="viridis", scalar_bar_args={"title": by})
    eyes = np.asarray(data["eyes"], np.float64)
    if len(eyes) >= 2:
        plotter.add_mesh(pv.lines_from_points(eyes), color="red", line_width=3)
    plotter.camera_position = "iso"
    if off:
        out = Path(screenshot)
        if not out.parent.is_dir():
            raise OutputError("cannot write: folder does not exist", out)
        tmp = out.with_name(f".{out.name}.tmp.png")
        try:
            plotter.screenshot(str(tmp))
            tmp.replace(out)
        except OSError as exc:
            tmp.unlink(missing_ok=True)
            raise OutputError(f"cannot write: {exc.strerror or exc}", out) from None
        finally:
            plotter.close()
    else:
        plotter.show()


def check_display() -> None:
    """GLUnavailableError when a window cannot open: on Linux and other X11/Wayland
    systems, neither DISPLAY nor WAYLAND_DISPLAY is set."""
    import os
    import sys

    from skypoint.errors import GLUnavailableError

    if sys.platform in ("win32", "darwin") or os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return
    raise GLUnavailableError("no display to open a window on (DISPLAY is not set); use --screenshot OUT.png "
                             "to render offscreen")
