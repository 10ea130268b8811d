"""Figures: the ``rsolc plot`` group and its subcommands."""

from __future__ import annotations

from pathlib import Path

import click

from rsolc_cli.options import number, overwrite_option


@click.group()
def plot() -> None:
    """Draw figures (PNG or PDF by the output's suffix).

    \b
    Example:
      rsolc plot brdf aluminum.json --theta-i 10 --theta-i 50 -o brdf.png
    """


def check_figure(output: str, overwrite: bool, *inputs: str | None) -> None:
    """A figure's output, before the work: .png or .pdf, new (or --overwrite),
    a regular file in a writable directory, none of the inputs."""
    from rsolc.fileio import check_output, check_plot_suffix

    check_output(output, overwrite=overwrite, inputs=inputs)
    check_plot_suffix(output)


@plot.command("brdf")
@click.argument("material", type=click.Path(dir_okay=False))
@click.option(
    "--theta-i",
    "theta_i",
    type=number(),
    multiple=True,
    required=True,
    help="Incidence zenith angle in degrees (repeatable).",
)
@click.option(
    "--data",
    type=click.Path(dir_okay=False),
    default=None,
    help="Measurements to overlay (standard CSV or LUMOS).",
)
@click.option("--drop-bad", is_flag=True, help="Drop bad rows of --data instead of failing.")
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False), default="brdf.png", show_default=True
)
@overwrite_option(help="Replace an existing figure.")
def plot_brdf_cmd(
    material: str,
    theta_i: tuple[float, ...],
    data: str | None,
    drop_bad: bool,
    output: str,
    overwrite: bool,
) -> None:
    """Render a fitted material's BRDF over viewing directions (paper Fig. 6).

    MATERIAL is a JSON written by fit-brdf (or any JSON with the eight keys).

    \b
    Example:
      rsolc plot brdf aluminum.json --theta-i 10 --theta-i 50 \\
          --data data/brdf/synthetic_aluminum.csv -o aluminum.png
    """
    check_figure(output, overwrite, material, data)
    from rsolc.plots.brdf import plot_brdf
    from rsolc.reflectance.materials import read_material_json
    from rsolc.reflectance.measurements import read_measurements

    mat = read_material_json(material)
    meas = read_measurements(data, drop_bad=drop_bad) if data else None
    out = plot_brdf(mat, theta_i, output, data=meas, title=Path(material).name)
    click.echo(f"wrote {out}")


@plot.command("curve")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option(
    "--index",
    "-i",
    default=0,
    show_default=True,
    type=click.IntRange(0),
    help="Curve index in a dataset (ignored for a recording).",
)
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False), default="curve.png", show_default=True
)
@overwrite_option(help="Replace an existing figure.")
def plot_curve_cmd(file: str, index: int, output: str, overwrite: bool) -> None:
    """Draw one curve as the paper's Figs. 7-10 (dataset HDF5 or ECSV recording).

    \b
    Example:
      rsolc plot curve data.h5 --index 3 -o curve3.png
      rsolc plot curve recording.ecsv -o rec.pdf
    """
    check_figure(output, overwrite, file)
    from rsolc.dataset.store import load_curve
    from rsolc.plots.curves import plot_curve

    out = plot_curve(load_curve(file, index), output)
    click.echo(f"wrote {out}")


@plot.command("dataset")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False), default="dataset.png", show_default=True
)
@overwrite_option(help="Replace an existing figure.")
def plot_dataset_cmd(file: str, output: str, overwrite: bool) -> None:
    """Class balance, peak-SNR histogram and the pass-geometry maps of Fig. 4.

    \b
    Example:
      rsolc plot dataset data.h5 -o data.png
    """
    check_figure(output, overwrite, file)
    from rsolc.dataset.store import read_dataset
    from rsolc.plots.dataset import plot_dataset

    out = plot_dataset(read_dataset(file), output)
    click.echo(f"wrote {out}")
