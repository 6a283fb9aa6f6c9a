"""The one place that creates moderngl contexts.

Headless work (shadow maps, ID buffers, export) uses EGL, which Mesa's
llvmpipe provides on machines without a GPU or display. `play` gets its
context from its window instead. Compute shaders need OpenGL 4.3.
"""
from __future__ import annotations

import functools
import os

from skypoint.errors import GLUnavailableError

#: OpenGL version every skypoint program needs (compute shaders, SSBOs).
REQUIRED_GL = 430

INSTALL_HINT = ("install an OpenGL 4.3 driver with EGL, e.g. on Debian: "
                "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri (Mesa's llvmpipe works without a GPU)")


def create_context(require: int = REQUIRED_GL):
    """A new standalone (offscreen) moderngl context: EGL first, then the
    platform default (GLX/WGL). Raises GLUnavailableError with what to install."""
    import moderngl

    errors = []
    backends = ["egl", None]
    if os.environ.get("SKYPOINT_GL_BACKEND"):
        backends = [os.environ["SKYPOINT_GL_BACKEND"] or None]
    for backend in backends:
        try:
            kwargs = {"backend": backend} if backend else {}
            ctx = moderngl.create_standalone_context(require=require, **kwargs)
            return ctx
        except Exception as exc:  # glcontext raises plain Exceptions
            errors.append(f"{backend or 'default'}: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}")
    raise GLUnavailableError(f"no OpenGL {require // 100}.{require % 100 // 10} context could be made "
                             f"({'; '.join(errors)}); {INSTALL_HINT}")


@functools.lru_cache(maxsize=1)
def shared_context():
    """One offscreen context per process, reused by every headless renderer."""
    return create_context()


_PARKING: dict[int, object] = {}


def park_framebuffer(ctx) -> None:
    """Bind a 1x1 framebuffer kept for the context's lifetime."""
    key = id(ctx)
    if key not in _PARKING:
        _PARKING[key] = ctx.framebuffer([ctx.renderbuffer((1, 1))])
    _PARKING[key].use()


def renderer_name(ctx) -> str:
    """The GL renderer string, e.g. 'llvmpipe (LLVM 15.0.6, 256 bits)'."""
    return str(ctx.info.get("GL_RENDERER", "unknown"))


def is_software(ctx) -> bool:
    """True on Mesa's software rasterisers (llvmpipe, softpipe)."""
    name = renderer_name(ctx).lower()
    return "llvmpipe" in name or "softpipe" in name or "swrast" in name


def check_frame_size(resolution: tuple[int, int], ctx, source: str | None = None) -> None:
    """InputError naming `source` (the path file) when a (width, height) frame
    is past the context's largest texture, renderbuffer or viewport."""
    from skypoint.errors import InputError

    info = ctx.info
    vw, vh = info.get("GL_MAX_VIEWPORT_DIMS", (1 << 30, 1 << 30))
    side = min(int(info.get("GL_MAX_TEXTURE_SIZE", 1 << 30)), int(info.get("GL_MAX_RENDERBUFFER_SIZE", 1 << 30)))
    lw, lh = min(side, int(vw)), min(side, int(vh))
    w, h = resolution
    if w > lw or h > lh:
        raise InputError(f"'resolution' {w}x{h} is past this OpenGL's largest frame, {lw}x{lh} "
                         f"(GL_MAX_TEXTURE_SIZE, GL_MAX_RENDERBUFFER_SIZE, GL_MAX_VIEWPORT_DIMS of "
                         f"{renderer_name(ctx)})", source)
