"""GLSL programs loaded from the package's shader files.

One `.glsl` file holds every stage of a program, split by
`#if defined VERTEX_SHADER` / `FRAGMENT_SHADER` / `GEOMETRY_SHADER` /
`COMPUTE_SHADER` (the moderngl-window convention). `#include "name.glsl"`
pulls in shared code; `#line` directives keep compile errors pointing at the
right file and line, which ShaderError names.
"""
from __future__ import annotations

import re
from importlib import resources

from skypoint.errors import ShaderError

GLSL_VERSION = "#version 430 core"
STAGES = {"vertex_shader": "VERTEX_SHADER", "fragment_shader": "FRAGMENT_SHADER",
          "geometry_shader": "GEOMETRY_SHADER"}
_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$', re.M)


def shader_source(name: str) -> str:
    """Text of a shader file shipped in skypoint.shaders."""
    try:
        return resources.files("skypoint.shaders").joinpath(name).read_text()
    except FileNotFoundError:
        raise ShaderError("shader file missing from the installed package", f"skypoint/shaders/{name}") from None


def expand(name: str, files: list[str] | None = None) -> tuple[str, list[str]]:
    """Source with includes expanded and `#line L S` markers; S indexes `files`."""
    files = [] if files is None else files
    index = len(files)
    files.append(name)
    out = [f"#line 1 {index}"]
    for lineno, line in enumerate(shader_source(name).splitlines(), 1):
        m = _INCLUDE.match(line)
        if m:
            text, _ = expand(m.group(1), files)
            out.append(text)
            out.append(f"#line {lineno + 1} {index}")
        else:
            out.append(line)
    return "\n".join(out), files


def _stage_source(body: str, stage_define: str, defines: dict[str, object]) -> str:
    head = [GLSL_VERSION, f"#define {stage_define}"] + [f"#define {k} {v}" for k, v in defines.items()]
    return "\n".join(head) + "\n" + body


def _raise_compile_error(exc: Exception, files: list[str]) -> None:
    text = str(exc)
    # Mesa: "0:12(5): error: ...", NVIDIA: "0(12) : error ..."
    m = re.search(r"(\d+):(\d+)\(\d+\):\s*(error:.*)", text) or re.search(r"(\d+)\((\d+)\)\s*:\s*(error.*)", text)
    if m:
        src, line, msg = int(m.group(1)), int(m.group(2)), m.group(3).strip()
        fname = files[src] if src < len(files) else files[0]
        raise ShaderError(msg, f"shaders/{fname}", line) from None
    first = next((ln for ln in text.splitlines() if "error" in ln.lower()), text.splitlines()[0] if text else "")
    raise ShaderError(first.strip() or "compile/link failed", f"shaders/{files[0]}") from None


def load_program(ctx, name: str, defines: dict[str, object] | None = None, varyings: tuple[str, ...] = ()):
    """Compile and link the render stages found in shader file `name`."""
    defines = defines or {}
    body, files = expand(name)
    kwargs = {key: _stage_source(body, define, defines) for key, define in STAGES.items()
              if f"defined {define}" in body}
    try:
        return ctx.program(varyings=varyings, **kwargs)
    except Exception as exc:
        _raise_compile_error(exc, files)


def load_compute(ctx, name: str, defines: dict[str, object] | None = None):
    """Compile the compute stage of shader file `name`."""
    body, files = expand(name)
    try:
        return ctx.compute_shader(_stage_source(body, "COMPUTE_SHADER", defines or {}))
    except Exception as exc:
        _raise_compile_error(exc, files)
