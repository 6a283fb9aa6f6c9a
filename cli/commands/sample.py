"""`skypoint sample boxes|townscape --out DIR`: write a generated sample scene."""
from __future__ import annotations

import click


@click.group(name="sample")
def command() -> None:
    """Generate a sample scene: DIR/scene.obj (+ .mtl), DIR/path.json, DIR/sky.toml."""


@command.command(name="boxes")
@click.option("--out", required=True, type=click.Path(file_okay=False), help="Output folder.")
@click.option("--triangles", default=300_000, show_default=True, type=click.IntRange(min=12),
              help="Approximate triangle count (10 per box, 2 for the ground).")
@click.option("--seed", default=0, show_default=True, type=int, help="Random seed.")
def boxes(out: str, triangles: int, seed: int) -> None:
    """The paper's scene: random boxes on a ground plane, a 30-frame 512x512 street path, a clear sky."""
    from skypoint.samples.boxes import boxes_sample
    from skypoint.samples.writer import write_sample

    sample = boxes_sample(triangles, seed)
    write_sample(sample, out)
    click.echo(f"wrote {out}: {sample.scene.n_triangles} triangles, {sample.path.n_frames} frames at "
               f"{sample.path.resolution[0]}x{sample.path.resolution[1]}")


@command.command(name="townscape")
@click.option("--out", required=True, type=click.Path(file_okay=False), help="Output folder.")
@click.option("--seed", default=0, show_default=True, type=int, help="Random seed.")
def townscape(out: str, seed: int) -> None:
    """A small street grid with a 3-second flythrough: the demo scene."""
    from skypoint.samples.townscape import townscape_sample
    from skypoint.samples.writer import write_sample

    sample = townscape_sample(seed)
    write_sample(sample, out)
    click.echo(f"wrote {out}: {sample.scene.n_triangles} triangles, {sample.path.n_frames} frames at "
               f"{sample.path.resolution[0]}x{sample.path.resolution[1]}")
