"""`skypoint sky`: split a sky file into elements; summary, JSON, dome plot."""
from __future__ import annotations

import click


@click.command(name="sky")
@click.argument("sky_file", metavar="SKY.toml", type=click.Path(dir_okay=False))
@click.option("--elements", "elements", type=int, default=None,
              help="Target element count (adaptive split finds the epsilon). Default: the file's [sampling], else 471.")
@click.option("--epsilon", "epsilon", type=float, default=None,
              help="Energy threshold per element, integral of L dw (cd/m^2 sr).")
@click.option("--method", default="adaptive", show_default=True,
              help='"adaptive", "tregenza" (145 patches) or "reinhart:N" (144 N^2 + 1).')
@click.option("--json", "json_out", type=click.Path(dir_okay=False), default=None,
              help="Write epsilon, elements, sun and horizontal_illuminance as JSON.")
@click.option("--scene", "scene_files", multiple=True, type=click.Path(dir_okay=False), metavar="FILE",
              help="Scene file(s) whose origin and CRS give the sun's place and grid convergence "
                   "(a [sun] time without latitude/longitude needs it). Repeat for several files.")
@click.option("--plot", "plot_out", type=click.Path(dir_okay=False), default=None,
              help="Write a fisheye PNG of the sky luminance with the element boundaries.")
def command(sky_file: str, elements: int | None, epsilon: float | None, method: str,
            json_out: str | None, plot_out: str | None, scene_files: tuple[str, ...] = ()) -> None:
    """Split SKY.toml into sky elements (paper §3.1); print a summary, or write JSON / a plot."""
    import json

    import numpy as np

    from skypoint.errors import InputError, OutputError
    from skypoint.sky import load_sky, split_sky
    from skypoint.sky.report import elements_json

    if elements is not None and epsilon is not None:
        raise InputError("give --elements or --epsilon, not both")
    place = None
    if scene_files:
        from skypoint.scene import load_scene
        from skypoint.sky.place import scene_place

        place = scene_place(load_scene(list(scene_files)))
    sky = load_sky(sky_file, place=place)
    split = split_sky(sky, elements=elements, epsilon=epsilon, method=method)
    if plot_out is not None:
        from skypoint.sky.plot import plot_sky
        try:
            plot_sky(sky, split, plot_out)
        except OSError as exc:
            raise OutputError(f"cannot write the plot: {exc.strerror}", plot_out) from None
    if json_out is not None:
        try:
            with open(json_out, "w") as fh:
                json.dump(elements_json(sky, split), fh, indent=1)
                fh.write("\n")
        except OSError as exc:
            raise OutputError(f"cannot write the JSON: {exc.strerror}", json_out) from None
        if sky.place is not None:
            click.echo(sky.place.describe(), err=True)
        return
    horizontal = float(np.sum(split.energy * split.directions[:, 2]))
    eps = "n/a (fixed split)" if not np.isfinite(split.epsilon) else f"{split.epsilon:.6g} cd/m^2 sr"
    lines = [
        f"sky: {sky_file}  CIE type {sky.type}  fingerprint {sky.fingerprint()}",
        f"zenith luminance: {sky.zenith_luminance:.6g} cd/m^2",
        f"horizontal sky illuminance: {sky.horizontal_illuminance:.6g} lx "
        f"(elements sum {horizontal:.6g} lx)",
        f"elements: {len(split)} ({split.method}), epsilon {eps}",
        f"solid angle: {split.solid_angle.min():.3g} to {split.solid_angle.max():.3g} sr",
    ]
    if sky.sun is None:
        lines.append("sun: none")
    else:
        s = sky.sun
        lines.append(f"sun: altitude {s.altitude_deg:.4f} deg, azimuth {s.azimuth_deg:.4f} deg, "
                     f"direct normal {s.direct_normal_illuminance:.6g} lx "
                     f"(horizontal {s.direct_normal_illuminance * max(s.direction[2], 0.0):.6g} lx)")
        if sky.place is not None:
            lines.append(sky.place.describe())
    click.echo("\n".join(lines))
