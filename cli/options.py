"""Options shared by the commands that light points (illuminance, preprocess,
render) and those that load a scene (path too): one definition, so their names,
checks and help stay the same."""
from __future__ import annotations

import math
from typing import Callable

import click

from skypoint import defaults

#: Widest --exposure shift (stops): 2^30 = 1e9, past the whole range of daylight (the sun's disc
#: is 1.6e9 cd/m^2); 2^stops stays far from float overflow.
MAX_EXPOSURE_STOPS = 30.0


def check_exposure(ctx: click.Context, param: click.Parameter, value: float | None) -> float | None:
    """click callback: --exposure finite and within +-MAX_EXPOSURE_STOPS, else InputError."""
    from skypoint.errors import InputError

    if value is not None and not (math.isfinite(value) and abs(value) <= MAX_EXPOSURE_STOPS):
        raise InputError(f"must be a finite number of stops from {-MAX_EXPOSURE_STOPS:g} to "
                         f"{MAX_EXPOSURE_STOPS:g}, got {value}", "--exposure")
    return value

LIGHT_OPTIONS = (
    click.option("--backend", type=click.Choice(["auto", "gpu", "raycast"]), default="auto", show_default=True,
                 help="Visibility: gpu shadow maps or exact ray casting; auto takes gpu on a hardware OpenGL "
                      "renderer and raycast on a software one (llvmpipe)."),
    click.option("--no-lod", is_flag=True, help="Evaluate every sky element (no LOD)."),
    click.option("--mu", type=click.FloatRange(min=0.0), default=None,
                 help="LOD bound in lux x screen pixels on the light not evaluated element by element "
                      "(default: exposure white / 4 for the sampled residual, white / 816 for the scaled one; "
                      "the pooled one keeps each point's 2 brightest elements)."),
    click.option("--elements", type=click.IntRange(min=1, max=defaults.SKY.max_elements), default=None,
                 help="Sky elements (default: the sky file's [sampling], else 471)."),
)


def check_bounces_option(ctx: click.Context, param: click.Parameter, value: int) -> int:
    """click callback: --bounces within 0..defaults.BOUNCE.max_bounces, else InputError."""
    from skypoint.light.bounce import check_bounces

    return check_bounces(value, "--bounces")


#: Interreflection bounces (illuminance, preprocess, render): skypoint/light/bounce.py.
BOUNCES_OPTION = click.option(
    "--bounces", type=int, default=defaults.BOUNCE.bounces, show_default=True, callback=check_bounces_option,
    help=f"Bounces of light between surfaces on top of the direct light (0: direct only, the paper's; at most "
         f"{defaults.BOUNCE.max_bounces}): each gathers the light the surfaces a point sees reflect. "
         "See docs/interreflection.md.")


#: The LOD residual estimator (IlluminanceEngine's residual), for the commands
#: that colour many points (illuminance, preprocess).
RESIDUAL_OPTION = click.option(
    "--lod-residual", type=click.Choice(["auto", "sampled", "pooled", "scaled", "plain"]), default="auto",
    show_default=True,
    help="How LOD estimates the light of the elements it drops: pooled (raycast's auto with one sample per "
         "element: sampled sparsely, pooled over neighbouring points of a plane), sampled (raycast's auto "
         "with several samples: sampled at each point, unbiased), scaled (the gpu's auto: unshadowed, times "
         "the kept elements' visible fraction) or plain (unshadowed, the paper's ambient). "
         "See docs/lod.md#residual.")


def light_options(command: Callable) -> Callable:
    """Add --backend, --no-lod, --mu and --elements to a click command."""
    for option in reversed(LIGHT_OPTIONS):
        command = option(command)
    return command


#: The point renderer, for the commands that draw the database (play, export).
POINT_METHOD_OPTION = click.option(
    "--method", default="auto", show_default=True, type=click.Choice(defaults.POINTS.methods),
    help="Point renderer: auto (cpu on software GL, else compute), the compute-shader rasteriser, its single "
         "pass and display resolve as compiled CPU loops, or plain GL_POINTS.")


#: How a city file (CityJSON, CityGML) is read, for every command that loads a scene
#: (path, preprocess, render, illuminance): passed on as load_scene(..., lod=, materials=).
SCENE_OPTIONS = [
    click.option("--lod", "scene_lod", default=None, metavar="LOD",
                 help="CityJSON/CityGML level of detail to read, e.g. 2 or 2.2 (default: each object's highest). "
                      "Not the sky-element LOD of --no-lod."),
    click.option("--materials", "materials", type=click.Path(dir_okay=False), default=None,
                 help="Materials TOML: albedo per class ([classes] roof = [0.2, 0.2, 0.2]); docs/formats.md."),
]


def scene_options(command: Callable) -> Callable:
    """Add --lod and --materials (scene_lod, materials) to a click command."""
    for option in reversed(SCENE_OPTIONS):
        command = option(command)
    return command


def check_memory(ctx: click.Context, param: click.Parameter, value: str | None) -> int | None:
    """click callback: --memory SIZE (bytes, the default budget when not
    given) or 'all' (None: every point loaded, no streaming); InputError for
    anything else."""
    from skypoint.points.stream import parse_memory

    if value is not None and value.strip().lower() == "all":
        return None
    return parse_memory(value)


#: The streaming budget, for the commands that draw the database (play, export).
MEMORY_OPTION = click.option(
    "--memory", "memory", default=None, metavar="SIZE|all", callback=check_memory,
    help="Memory for resident points, e.g. 1.5GB or 800MB (default "
         f"{defaults.STREAM.memory_bytes // 1024**2}MB): only the chunks the current and coming frames need are "
         "read, the rest streams in; 'all' loads every point (the whole-database renderer).")


def say_memory(memory: int | None, given: bool) -> str:
    """The line play and export print at start about the budget."""
    from skypoint.points.stream import format_bytes

    if memory is None:
        return "memory: every point loaded (--memory all)"
    return f"memory: streaming within {format_bytes(memory)}{'' if given else ' (the default; --memory to change)'}"
