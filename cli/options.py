"""Options shared by the commands that light points (illuminance, preprocess,
render): one definition, so their names, checks and help stay the same."""
from __future__ import annotations

from typing import Callable

import click

from skypoint import defaults

LIGHT_OPTIONS = (
    click.option("--backend", type=click.Choice(["auto", "gpu", "raycast"]), default="auto", show_default=True,
                 help="Visibility: gpu shadow maps or exact ray casting; auto takes gpu on a hardware OpenGL "
                      "renderer and raycast on a software one (llvmpipe), where it is faster."),
    click.option("--no-lod", is_flag=True, help="Evaluate every sky element (no LOD)."),
    click.option("--mu", type=click.FloatRange(min=0.0), default=None,
                 help="LOD bound in lux x screen pixels on the light not evaluated element by element "
                      "(default: with the ray caster's sampled residual exposure white / 4; the pooled one "
                      "keeps each point's 2 brightest elements; white / 816 with the gpu's scaled ambient)."),
    click.option("--elements", type=click.IntRange(min=1), default=None,
                 help="Sky elements (default: the sky file's [sampling], else 471)."),
)


#: The LOD residual estimator (IlluminanceEngine's ambient), for the commands
#: that colour many points (illuminance, preprocess).
RESIDUAL_OPTION = click.option(
    "--lod-residual", type=click.Choice(["auto", "sampled", "pooled", "scaled", "plain"]), default="auto",
    show_default=True,
    help="How LOD estimates the light of the elements it drops: pooled (raycast's auto with one sample per "
         "element, as a database's colouring: sampled sparsely and pooled over neighbouring points of a "
         "plane; 2-3x faster than --no-lod on the boxes database and nearer a converged reference than it), "
         "sampled (raycast's auto with several samples: sampled at each point, unbiased), scaled (the gpu's "
         "auto: unshadowed, times the visible fraction of the kept elements) or plain (unshadowed, the "
         "paper's ambient). See the README.")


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
