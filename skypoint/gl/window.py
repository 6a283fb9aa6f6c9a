"""The `play` window's GL side: a moderngl context on the OpenGL context
current in the window (the window and its events are pyglet's,
skypoint.render.play)."""
from __future__ import annotations

from skypoint.gl.context import REQUIRED_GL


def window_context(require: int = REQUIRED_GL):
    """A moderngl context on the window's current OpenGL context (4.3 by default)."""
    import moderngl

    return moderngl.create_context(require=require)
