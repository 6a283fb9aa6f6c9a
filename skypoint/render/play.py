"""`play`: the stored flythrough in a window at the path's fps (paper §4.3
playback), and its offscreen benchmark.

Window: pyglet (works under Xvfb) with a moderngl context made on it; the
point renderer draws straight into the window's framebuffer. Keys: space
play/pause, left/right step a frame, [ / ] slower/faster, mouse drag + W/A/D
(Z back, Q/E down/up) fly freely, R back to the path, - / = exposure, S
screenshot, H HUD, Esc quit. S is the screenshot key, so backwards is Z.
Time of day (a render.play_time.PlayClock, `play --time`): , and . a quarter
hour back/on, < and > (shift) a day, T the day cycle; the points relight
and the sky follows (docs/playback.md#time-of-day).
Every key's effect is reported through `log` as one `state ...` line.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import numpy as np

from skypoint import defaults
from skypoint.errors import GLUnavailableError
from skypoint.render.export import PlaybackSource, path_exposure
from skypoint.render.play_camera import PlayState


def benchmark(source: PlaybackSource, method: str = "auto", min_seconds: float = 2.0, ctx=None,
              log: Callable[[str], None] | None = None, started: float | None = None,
              frames: range | None = None, clock=None, colours=None) -> dict:
    """Render the path offscreen (sRGB frames read back, as a window shows
    them) as fast as possible: {"fps", "points", "points_per_second",
    "frames", "method", "renderer", "resolution", "first_frame_s"}, and
    for a streamed source "stream" (the budget, peak resident bytes, chunks
    read, evicted, waits). log: told when the warm-up frame compiles the cpu
    method's loops. started: the time.perf_counter() the database began to
    be opened, for first_frame_s (default: when the renderer is made).
    frames: the path frames drawn, in order (default all). clock, colours:
    render.play_time's, the frames relit at the clock's instant."""
    from skypoint.gl.context import renderer_name, shared_context
    from skypoint.points.cpu import COMPILE_NOTICE
    from skypoint.points.sky import sky_map
    from skypoint.camera.view import View
    from skypoint.render.export import make_source_renderer

    ctx = ctx or shared_context()
    path = source.path
    sky = source.sky if clock is None else clock.sky
    k_exp = path_exposure(sky, source.cloud)
    t_open = time.perf_counter() if started is None else started
    r = make_source_renderer(ctx, source, sky_map(sky), method, colours)
    frames = list(range(path.n_frames) if frames is None else frames)
    views = [View.from_path(path, k) for k in frames]
    if r.compiles_first_frame and log is not None:
        log(COMPILE_NOTICE)
    r.at_frame(frames[0])
    r.render_srgb(views[0], k_exp)  # compile and warm up
    first = time.perf_counter() - t_open
    n, drawn, t0 = 0, 0, time.perf_counter()
    while n < len(frames) or time.perf_counter() - t0 < min_seconds:
        r.at_frame(frames[n % len(views)])
        r.render_srgb(views[n % len(views)], k_exp)
        drawn += r.points_drawn
        n += 1
    dt = time.perf_counter() - t0
    out = {"fps": n / dt, "points": source.n_points, "points_per_second": drawn / dt, "frames": n,
           "method": r.method, "renderer": renderer_name(ctx), "resolution": list(path.resolution),
           "first_frame_s": first}
    streamer = getattr(r, "streamer", None)
    if streamer is not None:
        st = streamer.stats
        out["stream"] = {"memory_bytes": source.memory, "capacity_points": streamer.alloc.capacity,
                         "peak_resident_bytes": st.peak_slots * streamer.bytes_per_point,
                         "peak_frame_bytes": st.peak_frame_slots * streamer.bytes_per_point,
                         "chunks": len(streamer.counts), "read": st.read, "evicted": st.evicted,
                         "waits": st.waits, "wait_seconds": st.wait_seconds}
    r.release()
    return out


class PlayWindow:
    """The window app; `run()` blocks until the window closes."""

    def __init__(self, source: PlaybackSource, stops: float = 0.0, method: str = "auto",
                 screenshot_dir: str | Path = ".", log: Callable[[str], None] | None = None,
                 clock=None, colours=None, time_note: str | None = None):
        """clock, colours: a render.play_time PlayClock and its RelightColours
        (None: the stored colouring, the time keys log time_note once)."""
        import pyglet

        pyglet.options["shadow_window"] = False
        self.pyglet = pyglet
        self.source, self.log = source, log or (lambda line: None)
        self.state = PlayState(source.path, stops=stops)
        self.screenshot_dir = Path(screenshot_dir)
        w, h = source.path.resolution
        config = pyglet.gl.Config(major_version=4, minor_version=3, forward_compatible=True, double_buffer=True)
        try:
            self.window = pyglet.window.Window(w, h, caption="skypoint", config=config, vsync=False)
        except Exception as exc:  # NoSuchDisplayException, NoSuchConfigException
            raise GLUnavailableError(f"cannot open a window ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__}); "
                                     "set DISPLAY (or run under Xvfb), or use --benchmark offscreen") from None
        from skypoint.gl.window import window_context
        from skypoint.points.sky import sky_map
        from skypoint.render.export import make_source_renderer

        self.ctx = window_context()
        self.clock, self.time_note = clock, time_note
        sky = source.sky if clock is None else clock.sky
        self.renderer = make_source_renderer(self.ctx, source, sky_map(sky), method, colours)
        if clock is not None:
            clock.listeners.append(lambda new: self.renderer.set_sky(sky_map(new)))
        self.renderer.wait = False  # a streamed path frame draws what is there after the first
        self.base_exposure = path_exposure(sky, source.cloud)  # with a clock: its first instant's, kept
        self.keys = pyglet.window.key.KeyStateHandler()
        self.window.push_handlers(self.keys)
        self.window.push_handlers(on_draw=self.on_draw, on_key_press=self.on_key_press,
                                  on_mouse_drag=self.on_mouse_drag)
        self.hud = False
        self.label = pyglet.text.Label("", x=8, y=h - 8, anchor_y="top", font_size=11, color=(255, 255, 255, 255))
        self._want_shot = False
        self._times: list[float] = []
        self._last_title = 0.0

    # --- events ------------------------------------------------------------------
    def on_key_press(self, symbol: int, modifiers: int) -> None:
        key, s = self.pyglet.window.key, self.state
        actions = {key.SPACE: s.toggle, key.LEFT: lambda: s.step(-1), key.RIGHT: lambda: s.step(1),
                   key.BRACKETLEFT: lambda: s.faster(-1), key.BRACKETRIGHT: lambda: s.faster(1),
                   key.MINUS: lambda: s.expose(-1), key.EQUAL: lambda: s.expose(1),
                   key.R: s.back_to_path, key.H: self._toggle_hud}
        if symbol in (key.LSHIFT, key.RSHIFT, key.LCTRL, key.RCTRL, key.LALT, key.RALT):
            return  # a modifier alone does nothing (shift+. is a day on)
        if symbol in (key.COMMA, key.PERIOD, key.LESS, key.GREATER, key.T):
            if not self._time_key(symbol, modifiers):
                return
        elif symbol == key.S:
            self._want_shot = True
            return  # the screenshot line is the report
        elif symbol in (key.W, key.A, key.D, key.Z) or (symbol in (key.Q, key.E) and s.free):
            s.leave_path()  # flying starts at the press; tick() moves while held
        elif symbol in actions:
            actions[symbol]()
        elif symbol in (key.ESCAPE, key.Q) and not s.free:
            _ = self.ctx.error  # pyglet checks glGetError after its own calls: start clean
            self.window.close()
            return
        self.report()

    def _time_key(self, symbol: int, modifiers: int) -> bool:
        """Step the clock or toggle its day cycle; False (nothing to report)
        without a clock, after saying why once."""
        key, c = self.pyglet.window.key, self.clock
        if c is None:
            if self.time_note is not None:
                self.log(self.time_note)
                self.time_note = None
            return False
        day = symbol in (key.LESS, key.GREATER) or bool(modifiers & key.MOD_SHIFT)
        sign = -1 if symbol in (key.COMMA, key.LESS) else 1
        if symbol == key.T:
            c.toggle_cycle()
        elif day:
            c.step_days(sign)
        else:
            c.step(sign * defaults.PLAY.time_step_min)
        return True

    def _toggle_hud(self) -> None:
        self.hud = not self.hud

    def on_mouse_drag(self, x, y, dx, dy, buttons, modifiers) -> None:
        self.state.look(dx, dy)

    def report(self) -> None:
        s = self.state
        clock = "" if self.clock is None else " " + self.clock.state()
        self.log(f"state frame={s.k} playing={int(s.playing)} free={int(s.free)} speed={s.speed:g} "
                 f"stops={s.stops:+g}{clock}")

    def tick(self, dt: float) -> None:
        key, s = self.pyglet.window.key, self.state
        fwd = float(self.keys[key.W]) - float(self.keys[key.Z])
        right = float(self.keys[key.D]) - float(self.keys[key.A])
        up = float(self.keys[key.E]) - float(self.keys[key.Q]) if s.free else 0.0
        if fwd or right or up:
            s.fly(fwd, right, up, dt)
        s.advance(dt)
        if self.clock is not None and self.clock.advance(dt):
            self.report()

    def on_draw(self) -> None:
        s = self.state
        k_exp = self.base_exposure * 2.0 ** s.stops
        self.ctx.screen.use()
        # off the path the full reach: fewer holes where the camera comes
        # nearer than the path did (on it, the database's own reach)
        self.renderer.max_splat_px = defaults.POINTS.max_splat_px if s.free else self.renderer.cloud.max_splat_px
        self.renderer.at_frame(None if s.free else s.k)
        self.renderer.draw(s.view(), k_exp, display=True, framebuffer=self.ctx.screen)
        if self._want_shot:
            self._want_shot = False
            self._screenshot()
        now = time.perf_counter()
        self._times = [t for t in self._times if now - t < 1.0] + [now]
        if self.hud:
            self.label.text = (f"{len(self._times)} fps  frame {s.k}/{s.path.n_frames}  "
                               f"{self.renderer.points_drawn:,} points  {s.stops:+g} EV  {self.renderer.method}")
            if self.clock is not None:
                self.label.text += "  " + self.clock.hud()
            _ = self.ctx.error  # pyglet checks glGetError after each call: start clean
            self.label.draw()
        _ = self.ctx.error  # moderngl leaves GL errors unread; pyglet would raise them as its own
        if now - self._last_title > 0.5:
            self._last_title = now
            where = "free" if s.free else f"frame {s.k}/{s.path.n_frames}"
            self.window.set_caption(f"skypoint - {where} - {len(self._times)} fps")

    def _screenshot(self) -> None:
        from skypoint.render.frames_io import write_png

        w, h = self.source.path.resolution
        data = np.frombuffer(self.ctx.screen.read(viewport=(0, 0, w, h), components=3, alignment=1), np.uint8)
        out = self.screenshot_dir / f"skypoint_frame_{self.state.k:05d}.png"
        write_png(out, data.reshape(h, w, 3)[::-1].copy())
        self.log(f"screenshot {out}")

    def run(self) -> None:
        self.pyglet.clock.schedule_interval(self.tick, 1.0 / 120.0)
        if self.renderer.compiles_first_frame:  # the first on_draw waits for it
            from skypoint.points.cpu import COMPILE_NOTICE

            self.log(COMPILE_NOTICE)
        self.log(f"ready {self.source.n_points} points, {self.source.path.n_frames} frames, "
                 f"method {self.renderer.method}")
        self.report()
        self.pyglet.app.run(interval=0)  # the window's context, and with it the renderer, ends here
