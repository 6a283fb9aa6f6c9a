"""Time of day in `play` (docs/playback.md#time-of-day): a clock the keys
step, the sky it gives (the colouring's or a sky file's type and
brightness, the sun from place and time, as the shadow study's sky_at) and
a ChunkColours provider that relights each resident chunk from its stored
sky visibility plus one sun ray per point under that sky.

No pyglet and no GL here (the window, skypoint.render.play, drives it).
"""
from __future__ import annotations

import datetime as dt
import threading
from typing import Callable

import numpy as np

from skypoint import defaults
from skypoint.render.study import _scene_place, _sky_template, clock_time, sky_at


class RelightColours:
    """points.colours.ChunkColours: a chunk's rgb and lux relit under the
    current sky (set_sky) from its stored sky-cell visibility (basis: the
    database's SkyBasis) and one sun ray per point through rays() (a
    light.rays caster, made on first use)."""

    def __init__(self, basis, rays: Callable[[], object]):
        self.basis, self._rays = basis, rays
        self.version = 0
        self._light: tuple[object, object] | None = None  # (sky, its SkyLight), swapped whole
        self._ray_lock = threading.Lock()  # the prefetch thread and the main thread both relight

    def set_sky(self, sky) -> None:
        """Relight under `sky` from now on: every resident chunk is coloured again."""
        from skypoint.light.relight_kernel import sky_light

        self._light = (sky, sky_light(sky, self.basis))  # before the version: a chunk of the new version has the new sky
        self.version += 1

    def colours(self, db, chunk: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        from skypoint.db.codec import decode_octahedral
        from skypoint.light.relight_kernel import relight_points
        from skypoint.light.sky_basis import COLUMN
        from skypoint.light.sky_visibility import sun_visible

        if self._light is None:
            raise RuntimeError("RelightColours.set_sky was never called")
        sky, light = self._light
        cols = db.read_chunk_columns(chunk, n, ("position", "normal_oct", "albedo", COLUMN))
        normals = decode_octahedral(cols["normal_oct"])
        sun = sky.sun if sky.sun is not None and sky.sun.direct_normal_illuminance > 0 else None
        lit = None
        if sun is not None:
            with self._ray_lock:
                lit = sun_visible(self._rays(), cols["position"].astype(np.float64), normals, sun)
        # parallel loops beside the window thread's (the cpu method): numba's OpenMP layer is thread-safe (jit.py)
        sky_lux, sun_lux, rgb = relight_points(cols[COLUMN], normals, np.asarray(cols["albedo"], np.float32),
                                               light, lit)
        return rgb, sky_lux + sun_lux

    def invalidate(self) -> None:
        self.version += 1


class PlayClock:
    """The instant `play` lights the points at: step(minutes), step_days(n),
    the T day cycle (advance), each change giving a new sky to `on_sky`.
    template/source: the sky (TOML dict, its file or None) whose [sun] is moved;
    place: the database's ScenePlace."""

    def __init__(self, template: dict, place, source: str | None, when: dt.datetime,
                 on_sky: Callable[[object], None]):
        self.template, self.place, self.source = template, place, source
        self.listeners = [on_sky]  # each told the new sky (the provider, then the window's sky map)
        self.cycling = False
        self._cycle_min = 0.0
        self.when = when
        self.sky = sky_at(template, when, place, source)  # InputError here, before a window opens
        on_sky(self.sky)

    def _set(self, when: dt.datetime) -> None:
        self.sky = sky_at(self.template, when, self.place, self.source)
        self.when = when
        for tell in self.listeners:
            tell(self.sky)

    def step(self, minutes: float) -> None:
        self._set(self.when + dt.timedelta(minutes=minutes))

    def step_days(self, n: int) -> None:
        """n days on at the same local clock time."""
        self._set(self.when + dt.timedelta(days=n))

    def toggle_cycle(self) -> None:
        self.cycling = not self.cycling
        self._cycle_min = 0.0

    def advance(self, seconds: float) -> bool:
        """While cycling: time runs at PLAY.day_cycle_min_per_s, the sky moving
        in PLAY.time_step_min steps (each a relight); True when it moved."""
        if not self.cycling:
            return False
        self._cycle_min += seconds * defaults.PLAY.day_cycle_min_per_s
        step = defaults.PLAY.time_step_min
        if self._cycle_min < step:
            return False
        n = int(self._cycle_min // step)
        self._cycle_min -= n * step
        self.step(n * step)
        return True

    def sun_angles(self) -> tuple[float, float] | None:
        sun = self.sky.sun
        return None if sun is None else (float(sun.altitude_deg), float(sun.azimuth_deg))

    def state(self) -> str:
        """The log's time fields: time=ISO8601 sun_alt= sun_az= cycle=."""
        angles = self.sun_angles()
        sun = "sun_alt=none sun_az=none" if angles is None else f"sun_alt={angles[0]:.1f} sun_az={angles[1]:.1f}"
        return f"time={self.when.isoformat(timespec='minutes')} {sun} cycle={int(self.cycling)}"

    def hud(self) -> str:
        """'2026-03-21 09:15 +01:00  sun 23.4 deg up, azimuth 120.3 deg'."""
        angles = self.sun_angles()
        sun = "no sun" if angles is None else f"sun {angles[0]:.1f} deg up, azimuth {angles[1]:.1f} deg"
        return f"{clock_time(self.when)}  {sun}"


def play_clock(db_path, when: dt.datetime, sky_file: str | None, colouring: str | None,
               require_visibility: Callable, database_scene: Callable) -> tuple[PlayClock, RelightColours]:
    """The clock at `when` and its relight provider for the database at
    db_path: DatabaseError (naming `skypoint visibility DB`) without stored
    visibility, InputError for a sky that cannot be placed at that time.
    require_visibility/database_scene: skypoint.preprocess.visibility's (the
    CLI passes them; the render tier may not import the preprocess one)."""
    from skypoint.db import open_database

    with open_database(db_path, mode="r") as db:
        basis = require_visibility(db)
        template, source = _sky_template(db, sky_file, colouring)
        place = _scene_place(db)
    engine: dict[str, object] = {}

    def rays():
        if "rays" not in engine:
            from skypoint.light.rays import ray_caster

            with open_database(db_path, mode="r") as db:
                engine["rays"] = ray_caster(database_scene(db))
        return engine["rays"]

    colours = RelightColours(basis, rays)
    return PlayClock(template, place, source, when, colours.set_sky), colours
