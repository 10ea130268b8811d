"""The main job and mesh inspection: ``rsolc demo``, ``rsolc mesh-info``."""

from __future__ import annotations

from typing import Any

import click

from rsolc_cli.options import (
    MAX_WORKERS,
    json_option,
    materials_option,
    number,
    overwrite_option,
    seed_option,
)
from rsolc_cli.outputs import (
    JsonCommand,
    check_outputs,
    emit_json,
    shipped_data,
    shipped_models,
    to_stdout,
)


@click.command(cls=JsonCommand)
@click.option(
    "--curves",
    "-n",
    default=40,
    show_default=True,
    type=click.IntRange(4, 10_000),
    help="Number of curves (the four classes in turn).",
)
@seed_option(help="Seed; curve i's draws depend only on (seed, i).")
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False),
    default="out/demo",
    show_default=True,
    help="Where the dataset, figures and recording go.",
)
@click.option("--workers", default=2, show_default=True, type=click.IntRange(1, MAX_WORKERS))
@click.option(
    "--cache-dir",
    type=click.Path(file_okay=False),
    default=None,
    help="Pass-catalogue cache (default $RSOLC_CACHE_DIR or ~/.cache/rsolc).",
)
@json_option("the summary", legacy_flag=True)
@overwrite_option(help="Replace an existing --json file (the files in --out always are).")
def demo(
    curves: int,
    seed: int,
    out_dir: str,
    workers: int,
    cache_dir: str | None,
    json_out: str | None,
    overwrite: bool,
) -> None:
    """The main job: a small labelled dataset on the shipped defaults, and its plots.

    Simulates the shipped 1.5U CubeSat on CryoSat-2 passes over Atlanta in
    2015 (telescope, site and materials as shipped), writes the dataset, an
    overview figure, one figure per class and an ECSV recording, and prints
    a table of the curves and where the files are.

    \b
    Example:
      rsolc demo --curves 40 --seed 0 --out out/demo
      rsolc demo --curves 8 --seed 1 --json - | jq .files
    """
    from rsolc.vocabulary import CLASS_NAMES

    # What the main job writes in --out, always replaced: checked before the work,
    # with --json, against the shipped files and model it reads.
    files = ("demo.h5", "dataset.png", "curve_0.ecsv", *(f"curve_{c}.png" for c in CLASS_NAMES))
    check_outputs(
        json_out,
        directory=(out_dir, files),
        inputs=(*shipped_data(), *shipped_models()),
        overwrite=overwrite,
    )
    from rsolc.demo import run_demo

    say = None if to_stdout(json_out) else (lambda msg: click.echo(msg, err=True))
    result = run_demo(
        out_dir, n_curves=curves, seed=seed, workers=workers, cache_dir=cache_dir, say=say
    )
    summary = {"curves": [r.as_dict() for r in result.rows], "files": result.files}
    if to_stdout(json_out):
        emit_json(summary, json_out)
        return
    click.echo(
        f"{'#':>3} {'class':<13}{'maneuver':<23}{'w0 deg/s':>9}{'max el':>8}"
        f"{'peak SNR':>10}{'peaks':>6}{'med DC':>9}  split  predicted (p)"
    )
    for r in result.rows:
        click.echo(
            f"{r.index:>3} {r.label:<13}{r.kind:<23}{r.omega0_deg_s:>9.1f}"
            f"{r.max_elevation_deg:>8.1f}{r.peak_snr:>10.1f}{r.magnitude_peaks:>6d}"
            f"{r.median_counts:>9.0f}  {r.split:<5}  {r.predicted} ({r.p_predicted:.2f})"
        )
    correct = sum(r.predicted == r.label for r in result.rows)
    click.echo(f"shipped model: {correct} of {len(result.rows)} curves classified correctly")
    click.echo("files:")
    for name, path in result.files.items():
        click.echo(f"  {name:<22}{path}")
    emit_json(summary, json_out)


@click.command("mesh-info", cls=JsonCommand)
@click.argument("mesh", type=click.Path(dir_okay=False))
@materials_option("-m", help="Material table (default: the shipped one).")
@click.option(
    "--scale",
    default=1.0,
    show_default=True,
    type=number(1e-9, 1e3),
    help="File units to metres (0.001 for millimetres).",
)
@click.option(
    "--default-material", default=None, help="Material for faces that name none (STL, PLY)."
)
@json_option("the facets", legacy_flag=True)
@overwrite_option(help="Replace an existing --json file.")
def mesh_info(
    mesh: str,
    materials: str | None,
    scale: float,
    default_material: str | None,
    json_out: str | None,
    overwrite: bool,
) -> None:
    """Load a mesh against a material table and report its facets.

    \b
    Example:
      rsolc mesh-info data/meshes/range_a_1p5u.obj -m data/materials.toml
      rsolc mesh-info data/meshes/range_a_1p5u.obj --json - | jq .total_area_m2
    """
    check_outputs(json_out, inputs=(mesh, materials, *shipped_data()), overwrite=overwrite)
    from rsolc.paths import DEFAULT_MATERIALS, data_path
    from rsolc.reflectance.satellite import load_satellite

    model = load_satellite(
        mesh,
        materials or data_path(DEFAULT_MATERIALS),
        scale=scale,
        default_material=default_material,
    )
    info: dict[str, Any] = {
        "mesh": mesh,
        "facets": model.n_facets,
        "dropped_faces": model.dropped_faces,
        "area_m2": model.area_by_material(),
        "total_area_m2": float(model.areas.sum()),
    }
    if to_stdout(json_out):
        emit_json(info, json_out)
        return
    click.echo(
        f"{mesh}: {info['facets']} facets ({info['dropped_faces']} zero-area dropped), "
        f"{info['total_area_m2']:.6f} m^2"
    )
    for name, area in info["area_m2"].items():
        click.echo(f"  {name:<16}{area:.6f} m^2")
    emit_json(info, json_out)
