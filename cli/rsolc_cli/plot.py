"""Figures: the ``rsolc plot`` group and its subcommands."""

from __future__ import annotations

from pathlib import Path

import click

from rsolc_cli.options import json_option, number, overwrite_option, seed_option, track_options
from rsolc_cli.outputs import JsonCommand, check_outputs, emit_json, shipped_data, to_stdout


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
    check_outputs(plot=output, inputs=inputs, overwrite=overwrite)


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
@track_options
@overwrite_option(help="Replace an existing figure.")
def plot_curve_cmd(
    file: str, index: int, output: str, track: str | None, channel: int | None, overwrite: bool
) -> None:
    """Draw one curve as the paper's Figs. 7-10 (dataset HDF5, ECSV or CSV
    recording, or one track of an MMT file).

    \b
    Example:
      rsolc plot curve data.h5 --index 3 -o curve3.png
      rsolc plot curve recording.ecsv -o rec.pdf
      rsolc plot curve data/real/mmt_cara_tracks.csv --track 18905819 -o starlink.png
    """
    check_figure(output, overwrite, file)
    from rsolc.dataset.store import load_curve
    from rsolc.plots.curves import plot_curve

    out = plot_curve(load_curve(file, index, track=track, channel=channel), output)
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


@plot.command("effect", cls=JsonCommand)
@click.argument("physics", metavar="EFFECTS")
@click.option(
    "--index",
    "-i",
    default=0,
    show_default=True,
    type=click.IntRange(0, 10**9),
    help="Curve of the default configuration (as `rsolc simulate` draws it).",
)
@seed_option()
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False), default="effect.png", show_default=True
)
@json_option("Δχ² and the curve", legacy_flag=True)
@overwrite_option(help="Replace an existing figure.")
def plot_effect_cmd(
    physics: str, index: int, seed: int, output: str, json_out: str | None, overwrite: bool
) -> None:
    """The same curve with and without optional physics, and the difference over the noise.

    EFFECTS uses the --physics syntax (docs/formats.md). The curve is curve
    INDEX of `rsolc simulate --seed SEED` on the shipped defaults; the
    figure shows the expected signal both ways, (mu_with - mu)/sigma and the
    cumulative delta-chi^2 a fit without the effect would be left with.

    \b
    Example:
      rsolc plot effect earthshine:albedo=0.3 --index 12 -o earthshine.png
      rsolc plot effect "earth_shadow,twilight_sky" --index 5 --seed 2 --json fx.json
    """
    check_outputs(json_out, plot=output, inputs=shipped_data(), overwrite=overwrite)
    from rsolc.dataset.compare import compare_effects
    from rsolc.dataset.draws import SimulationConfig
    from rsolc.dataset.jobs import _load, prepare_job
    from rsolc.physics import parse_effects
    from rsolc.plots.effects import plot_effect_comparison

    effects = parse_effects(physics)
    state = _load(prepare_job())
    cfg = SimulationConfig(n_curves=1, seed=seed)  # curve INDEX's draws need no others
    cmp = compare_effects(index, cfg, state, effects)
    out = plot_effect_comparison(cmp, output)
    if not to_stdout(json_out):
        click.echo(
            f"wrote {out} (delta chi^2 = {cmp.delta_chi2:.1f} over {cmp.time_s.size} samples)"
        )
    report = {
        "figure": str(out),
        "effects": [e.as_dict() for e in effects],
        "delta_chi2": cmp.delta_chi2,
        "max_abs_normalised_difference": cmp.max_abs_normalised_difference,
        "curve": cmp.meta,
    }
    emit_json(report, json_out)
