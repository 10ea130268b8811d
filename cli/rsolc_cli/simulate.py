"""Labelled datasets: ``rsolc simulate``, ``rsolc export-curve``."""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

import click

from rsolc_cli.options import (
    MAX_WORKERS,
    materials_option,
    mesh_option,
    number,
    overwrite_option,
    physics_option,
    quiet_option,
    seed_option,
    site_option,
    telescope_option,
)
from rsolc_cli.outputs import check_outputs, dataset_inputs, shipped_data

if TYPE_CHECKING:
    from rsolc.physics import EffectSetting

#: Bounds of the options, as SimulationConfig's (rsolc.dataset.draws, not
#: imported here: it loads numpy).
MAX_CURVES = 1_000_000
MAX_DURATION_S = 3600.0
MAX_RATE_HZ = 1000.0
#: Seconds to wait for a --scheduler to answer before giving up.
SCHEDULER_TIMEOUT_S = 5.0


@click.command()
@click.option(
    "-n",
    "--curves",
    "n_curves",
    default=7500,
    show_default=True,
    type=click.IntRange(1, MAX_CURVES),
    help="Number of curves (classes drawn in turn: balanced).",
)
@seed_option()
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False), required=True, help="The dataset (HDF5)."
)
@click.option(
    "--duration",
    "duration_s",
    default=120.0,
    show_default=True,
    type=number(1.0, MAX_DURATION_S),
    help="Curve length T_s in seconds.",
)
@click.option(
    "--rate",
    "rate_hz",
    default=10.0,
    show_default=True,
    type=number(0.1, MAX_RATE_HZ),
    help="Sampling rate in Hz.",
)
@click.option(
    "--classes",
    default=",".join(("accelerating", "inactive", "stabilizing", "tumbling")),
    show_default=True,
    help="Comma-separated classes to draw.",
)
@click.option(
    "--min-rotation",
    "min_rotation_deg",
    default=90.0,
    show_default=True,
    type=number(0.0, 1e7),
    help="Rotating maneuvers are redrawn until the body turns this far in the "
    "window, deg (0: the paper's ranges as printed).",
)
@click.option(
    "--tle",
    type=click.Path(dir_okay=False),
    default=None,
    help="TLE history (default: the shipped CryoSat-2 2010-2022).",
)
@site_option()
@telescope_option()
@mesh_option()
@materials_option()
@click.option(
    "--min-elevation",
    "min_elevation_deg",
    default=30.0,
    show_default=True,
    type=number(0.0, 89.0),
    help="Lowest elevation of a pass, deg.",
)
@click.option(
    "--max-sun-altitude",
    "max_sun_altitude_deg",
    default=-12.0,
    show_default=True,
    type=number(-90.0, 0.0),
    help="The site is dark below this, deg.",
)
@click.option("--start", default=None, help="Only passes after this UTC time (ISO-8601).")
@click.option("--end", default=None, help="Only passes before this UTC time (ISO-8601).")
@click.option(
    "--workers",
    default=1,
    show_default=True,
    type=click.IntRange(1, MAX_WORKERS),
    help="Local worker processes.",
)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS",
    help="Run on an existing dask.distributed scheduler (tcp://host:port).",
)
@click.option(
    "--cache-dir",
    type=click.Path(file_okay=False),
    default=None,
    help="Where pass catalogues are cached (default $RSOLC_CACHE_DIR or ~/.cache/rsolc).",
)
@physics_option
@overwrite_option()
@quiet_option()
def simulate(
    n_curves: int,
    seed: int,
    output: str,
    duration_s: float,
    rate_hz: float,
    classes: str,
    min_rotation_deg: float,
    tle: str | None,
    site: str | None,
    telescope: str | None,
    mesh: str | None,
    materials: str | None,
    min_elevation_deg: float,
    max_sun_altitude_deg: float,
    start: str | None,
    end: str | None,
    workers: int,
    scheduler: str | None,
    cache_dir: str | None,
    effects: tuple[EffectSetting, ...],
    overwrite: bool,
    quiet: bool,
) -> None:
    """Simulate a labelled dataset of light curves from TLE passes (HDF5).

    Each curve: a visible, sunlit pass over a dark site, a 120 s window, a
    random orientation and axis, and one of the four maneuver classes with
    parameters from the paper's ranges, redrawn until the body turns at least
    --min-rotation degrees. Interrupted runs resume.

    \b
    Example:
      rsolc simulate -n 7500 --seed 1 -o data.h5 --workers 2
      rsolc simulate -n 200 --classes inactive,tumbling -o small.h5
    """
    from rsolc.dataset.jobs import input_files

    files = input_files(tle=tle, site=site, telescope=telescope, mesh=mesh, materials=materials)
    check_outputs(output, inputs=(*files.values(), *shipped_data()), overwrite=overwrite)
    if scheduler is not None:
        check_scheduler(scheduler)

    from rsolc.dataset.draws import ManeuverRanges, SimulationConfig
    from rsolc.dataset.jobs import prepare_job, simulate_dataset

    cfg = SimulationConfig(
        n_curves=n_curves,
        seed=seed,
        duration_s=duration_s,
        rate_hz=rate_hz,
        ranges=ManeuverRanges(min_rotation_deg=min_rotation_deg),
        classes=tuple(c.strip() for c in classes.split(",") if c.strip()),
        effects=effects,
    )
    say = (lambda msg: None) if quiet else (lambda msg: click.echo(msg, err=True))
    inputs = prepare_job(
        tle=tle,
        site=site,
        telescope=telescope,
        mesh=mesh,
        materials=materials,
        min_elevation_deg=min_elevation_deg,
        max_sun_altitude_deg=max_sun_altitude_deg,
        start=start,
        end=end,
        cache_dir=cache_dir,
        say=say,
    )
    if quiet:
        simulate_dataset(
            cfg, inputs, output, workers=workers, scheduler=scheduler, overwrite=overwrite
        )
    else:
        with click.progressbar(length=n_curves, label="simulating", file=sys.stderr) as bar:
            simulate_dataset(
                cfg,
                inputs,
                output,
                workers=workers,
                scheduler=scheduler,
                overwrite=overwrite,
                on_progress=bar.update,
            )
    click.echo(f"wrote {output} ({n_curves} curves x {cfg.n_samples} samples)")


def parse_scheduler(address: str) -> tuple[str, int]:
    """Host and port of a ``tcp://HOST:PORT`` (or ``tls://``) scheduler address.

    Raises
    ------
    InputError
        The address is not of that form (checked before connecting).
    """
    from rsolc.errors import InputError

    scheme, sep, rest = address.strip().partition("://")
    if not sep:
        scheme, rest = "tcp", address.strip()
    host, colon, port = rest.rpartition(":")
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host  # IPv6
    valid = (
        scheme in ("tcp", "tls")
        and bool(colon)
        and bool(host)
        and not any(c in host for c in "/ \t@?#")
        and port.isdigit()
        and 0 < int(port) < 65536
    )
    if not valid:
        raise InputError(
            f"--scheduler {address!r}: expected a dask scheduler address tcp://HOST:PORT "
            "(or tls://HOST:PORT), e.g. tcp://127.0.0.1:8786"
        )
    return host, int(port)


def check_scheduler(address: str, timeout_s: float = SCHEDULER_TIMEOUT_S) -> None:
    """Refuse a malformed scheduler address, or one that does not answer, before any work."""
    import socket

    from rsolc.errors import InputError

    host, port = parse_scheduler(address)
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except OSError as exc:
        reason = "no answer" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
        raise InputError(
            f"cannot reach the dask scheduler at {address}: {reason} (waited {timeout_s:g} s)"
        ) from None


@click.command("export-curve")
@click.argument("dataset", type=click.Path(dir_okay=False))
@click.option("--index", "-i", default=0, show_default=True, type=click.IntRange(0))
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False), required=True, help="The recording (.ecsv)."
)
@overwrite_option()
def export_curve_cmd(dataset: str, index: int, output: str, overwrite: bool) -> None:
    """Write one simulated curve as an ECSV recording (docs/formats.md).

    \b
    Example:
      rsolc export-curve data.h5 --index 7 -o curve7.ecsv
    """
    # The dataset and the files it names (its TLE history is read again).
    check_outputs(output, inputs=(dataset, *dataset_inputs(dataset)), overwrite=overwrite)
    from rsolc.dataset.store import export_curve

    out = export_curve(dataset, index, output, overwrite=overwrite)
    click.echo(f"wrote {out}")
