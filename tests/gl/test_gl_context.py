"""The GL tier must run wherever EGL exists: a skipped GL tier is a failure."""
from __future__ import annotations

import ctypes.util
import os
import sys

import numpy as np
import pytest

from skypoint.errors import ShaderError

pytestmark = pytest.mark.gl


def test_gl_tier_runs_where_egl_exists(gl_ctx):
    assert ctypes.util.find_library("EGL"), "libEGL missing: the GL tier cannot run (install libegl1 libegl-mesa0)"
    assert gl_ctx.version_code >= 430
    if os.environ.get("CI"):  # CI has no GPU: it must be Mesa's software rasteriser, really running
        from skypoint.gl.context import is_software

        assert is_software(gl_ctx), gl_ctx.info["GL_RENDERER"]


def test_selftest_shader_draws_exact_bytes(gl_ctx):
    """A 4x4 target filled by the package's _selftest shader: sRGB(0.5) = 188/255 exactly."""
    from skypoint.gl.programs import load_program

    prog = load_program(gl_ctx, "_selftest.glsl")
    vbo = gl_ctx.buffer(np.array([-1, -1, 3, -1, -1, 3], np.float32).tobytes())
    vao = gl_ctx.vertex_array(prog, [(vbo, "2f", "in_pos")])
    fbo = gl_ctx.simple_framebuffer((4, 4), components=4)
    fbo.use()
    fbo.clear()  # a new depth attachment is undefined until cleared (DEPTH_TEST may be on)
    vao.render()
    px = np.frombuffer(fbo.read(components=4), np.uint8).reshape(4, 4, 4)
    assert np.all(px[..., :3] == 188) and np.all(px[..., 3] == 255)
    gl_ctx.detect_framebuffer(0).use()  # never leave a released framebuffer bound
    for o in (fbo, vao, vbo, prog):
        o.release()


def test_shader_compile_error_names_file_and_line(gl_ctx, monkeypatch):
    from skypoint.gl import programs

    sources = {"broken.glsl": '#include "inc.glsl"\n#if defined VERTEX_SHADER\nvoid main() {\n  gl_Position = vec4(x);\n}\n#endif\n',
               "inc.glsl": "// helper\nfloat twice(float v) { return 2.0 * v; }\n"}
    monkeypatch.setattr(programs, "shader_source", lambda name: sources[name])
    with pytest.raises(ShaderError) as exc:
        programs.load_program(gl_ctx, "broken.glsl")
    assert exc.value.path == "shaders/broken.glsl" and exc.value.line == 4
    _ = gl_ctx.error  # reading the error flag clears anything the failed compile left


def test_core_tier_imports_no_gl():
    """Every module of the core tier (all of skypoint but the GL tier and what
    stands on it), imported together in a fresh interpreter, imports no GL."""
    code = ("import importlib, pkgutil, sys, skypoint\n"
            "upper = ('gl', 'render', 'preprocess', 'backends', 'testing', 'cli', 'samples', 'shaders', '__main__')\n"
            "names = [m.name for m in pkgutil.walk_packages(skypoint.__path__, 'skypoint.')\n"
            "         if m.name.split('.')[1] not in upper]\n"
            "for name in names:\n"
            "    importlib.import_module(name)\n"
            "gl = sorted(m for m in ('moderngl', 'moderngl_window', 'glcontext', 'pyglet') if m in sys.modules)\n"
            "assert not gl, f'the core tier imported {gl}'\n"
            "print(len(names))\n")
    import subprocess

    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert int(r.stdout) >= 40, r.stdout  # the walk found the core (scene, camera, sky, light, db, ...)
