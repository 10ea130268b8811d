"""Entry point of the ``rsolc`` command.

Commands parse, call the library and print. Heavy imports (numpy, the
engine) happen inside the commands so that ``rsolc --help`` is instant.
Every :class:`rsolc.errors.InputError` reaches the user through
:func:`main` as one line on stderr and exit status 2.
"""

from __future__ import annotations

import json
import sys
from typing import Any

import click

from rsolc._version import __version__


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="rsolc")
def cli() -> None:
    """Simulate, fit and diagnose ground-telescope light curves of satellites.

    \b
    Example:
      rsolc demo --curves 8 --seed 1
    """


@cli.command()
@click.option(
    "--curves",
    "-n",
    default=4,
    show_default=True,
    type=click.IntRange(1, 10_000),
    help="Number of curves (cycling through the four classes).",
)
@click.option(
    "--seed",
    default=0,
    show_default=True,
    type=click.IntRange(0),
    help="Seed; curve i's draws depend only on (seed, i).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
def demo(curves: int, seed: int, as_json: bool) -> None:
    """Simulate a few curves of the shipped CubeSat and summarise them.

    Uses the shipped mesh, material table, telescope and site on synthetic
    overhead passes (one maneuver class per curve).

    \b
    Example:
      rsolc demo --curves 4 --seed 0 --json
    """
    from rsolc.demo import run_demo

    rows = run_demo(curves, seed)
    if as_json:
        click.echo(json.dumps([r.as_dict() for r in rows], indent=2))
        return
    header = (
        f"{'#':>3} {'class':<13}{'maneuver':<23}{'w0 deg/s':>9}{'max el':>8}"
        f"{'peak SNR':>10}{'med DC':>9}{'mag min':>9}{'mag max':>9}"
    )
    click.echo(header)
    for r in rows:
        click.echo(
            f"{r.index:>3} {r.label:<13}{r.kind:<23}{r.omega0_deg_s:>9.1f}"
            f"{r.max_elevation_deg:>8.1f}{r.peak_snr:>10.1f}{r.median_counts:>9.0f}"
            f"{r.brightest_mag:>9.2f}{r.faintest_mag:>9.2f}"
        )


@cli.command("mesh-info")
@click.argument("mesh", type=click.Path(dir_okay=False))
@click.option(
    "--materials",
    "-m",
    type=click.Path(dir_okay=False),
    default=None,
    help="Material table (default: the shipped one).",
)
@click.option(
    "--scale",
    default=1.0,
    show_default=True,
    type=float,
    help="File units to metres (0.001 for millimetres).",
)
@click.option(
    "--default-material", default=None, help="Material for faces that name none (STL, PLY)."
)
@click.option("--json", "as_json", is_flag=True, help="Print as JSON.")
def mesh_info(
    mesh: str, materials: str | None, scale: float, default_material: str | None, as_json: bool
) -> None:
    """Load a mesh against a material table and report its facets.

    \b
    Example:
      rsolc mesh-info data/meshes/range_a_1p5u.obj -m data/materials.toml
    """
    from rsolc.model import load_satellite
    from rsolc.paths import DEFAULT_MATERIALS, data_path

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
    if as_json:
        click.echo(json.dumps(info, indent=2))
        return
    click.echo(
        f"{mesh}: {info['facets']} facets ({info['dropped_faces']} zero-area dropped), "
        f"{info['total_area_m2']:.6f} m^2"
    )
    for name, area in info["area_m2"].items():
        click.echo(f"  {name:<16}{area:.6f} m^2")


def main(argv: list[str] | None = None) -> None:
    """Run the CLI; user errors become one line on stderr and exit 2."""
    from rsolc.errors import InputError

    try:
        cli.main(args=argv, prog_name="rsolc", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("rsolc: aborted", err=True)
        sys.exit(130)
    except click.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except InputError as exc:
        click.echo(f"rsolc: error: {exc}", err=True)
        sys.exit(2)
    except KeyboardInterrupt:
        click.echo("rsolc: interrupted", err=True)
        sys.exit(130)


if __name__ == "__main__":
    main()
