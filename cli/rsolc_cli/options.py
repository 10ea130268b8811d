"""Options shared by several commands, one definition each.

Each is a decorator like ``click.option``; those whose help differs between
commands take it as a parameter. Nothing here imports more than click at
module level, so ``rsolc --help`` stays instant.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar

import click

if TYPE_CHECKING:
    from rsolc.physics import EffectSetting

FC = TypeVar("FC", bound=Callable[..., Any])

PHYSICS_HELP = (
    "Optional physics effects: name[:param=value...][,name...] "
    "(see docs/physics.md); none by default."
)


#: Largest seed (the dataset stores it as a 64-bit integer).
MAX_SEED = 2**63 - 1
#: Most local worker processes.
MAX_WORKERS = 256
#: Largest count-like option (epochs, iterations, particles, runs...).
MAX_COUNT = 1_000_000


class FiniteFloatRange(click.FloatRange):
    """A float option that must be finite (no nan, inf) and within its range.

    ``click.FloatRange`` lets nan through every bound and inf through a lower
    one; this refuses both with click's one-line "Invalid value" message.
    """

    name = "float range"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        number = click.FLOAT.convert(value, param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r} is not a finite number.", param, ctx)
        return super().convert(number, param, ctx)


def number(
    min: float | None = None,
    max: float | None = None,
    *,
    min_open: bool = False,
    max_open: bool = False,
) -> FiniteFloatRange:
    """The type of a float option: finite and within [min, max] (ends optionally open)."""
    return FiniteFloatRange(min, max, min_open=min_open, max_open=max_open)


def count(min: int = 0, max: int = MAX_COUNT) -> click.IntRange:
    """The type of an integer option: within [min, max]."""
    return click.IntRange(min, max)


def json_option(what: str = "the results", *, legacy_flag: bool = False) -> Callable[[FC], FC]:
    """``--json PATH|-`` (parameter ``json_out``: a path, ``-`` or None): every
    command's one spelling (rsolc_cli.outputs). ``legacy_flag``: the command
    once had a bare ``--json`` flag, still read as ``--json -`` (deprecated);
    the command then needs ``cls=JsonCommand``."""
    from rsolc_cli.outputs import JsonOption

    help = (
        f"Write {what} as JSON to PATH, or with - to standard output (which then holds it alone)."
    )
    if legacy_flag:
        help += (
            " A bare --json (deprecated) means --json -. So that old command lines keep their"
            " meaning, a word after --json is read as the command's argument where the command"
            " needs one more, or takes any number of files and the word is an existing file;"
            " --json=PATH always names the output."
        )
    return click.option(
        "--json",
        "json_out",
        cls=JsonOption,
        legacy_flag=legacy_flag,
        metavar="PATH|-",
        default=None,
        help=help,
    )


def search_options(f: FC) -> FC:
    """``--swarms``, ``--particles``, ``--iterations``: fit-curve's global search
    (defaults: rsolc.fit.defaults)."""
    from rsolc.fit.defaults import CURVE_ITERATIONS, CURVE_PARTICLES, CURVE_SWARMS

    for name, default, lo, hi, what in (
        ("--iterations", CURVE_ITERATIONS, 1, 100_000, "Iterations of each swarm."),
        ("--particles", CURVE_PARTICLES, 2, 10_000, "Particles of each swarm."),
        ("--swarms", CURVE_SWARMS, 1, 50, "Independent swarms, each refined by PRAXIS."),
    ):
        f = click.option(
            name, default=default, show_default=True, type=click.IntRange(lo, hi), help=what
        )(f)
    return f


def track_options(f: FC) -> FC:
    """``--track`` and ``--channel`` (parameters ``track``, ``channel``): which
    track of a Mini-MegaTORTORA file, and whether to keep one camera."""
    f = click.option(
        "--channel",
        default=None,
        type=click.IntRange(0, 1000),
        help="Keep this MMT channel only (default: channels recording one epoch are merged).",
    )(f)
    return click.option(
        "--track",
        default=None,
        help="The track of an MMT file holding several (classify: default every track).",
    )(f)


def seed_option(help: str | None = None) -> Callable[[FC], FC]:
    """``--seed`` (integer >= 0, default 0)."""
    return click.option(
        "--seed", default=0, show_default=True, type=click.IntRange(0, MAX_SEED), help=help
    )


def overwrite_option(help: str = "Replace an existing output.") -> Callable[[FC], FC]:
    """``--overwrite`` (flag)."""
    return click.option("--overwrite", is_flag=True, help=help)


def quiet_option(help: str = "No progress bar.") -> Callable[[FC], FC]:
    """``--quiet``/``-q`` (flag)."""
    return click.option("--quiet", "-q", is_flag=True, help=help)


def _profile_option(name: str, short: tuple[str, ...], help: str) -> Callable[[FC], FC]:
    return click.option(name, *short, type=click.Path(dir_okay=False), default=None, help=help)


def mesh_option(
    *short: str, help: str = "Satellite mesh (default: the 1.5U CubeSat)."
) -> Callable[[FC], FC]:
    """``--mesh`` (a mesh file; None: the shipped one)."""
    return _profile_option("--mesh", short, help)


def materials_option(
    *short: str, help: str = "Material table (default: Table 2)."
) -> Callable[[FC], FC]:
    """``--materials`` (a material table; None: the shipped one)."""
    return _profile_option("--materials", short, help)


def telescope_option(
    *short: str, help: str = "Telescope profile (default: the shipped 0.25 m)."
) -> Callable[[FC], FC]:
    """``--telescope`` (a telescope profile; None: the shipped one)."""
    return _profile_option("--telescope", short, help)


def site_option(
    *short: str, help: str = "Site profile (default: Atlanta, GA)."
) -> Callable[[FC], FC]:
    """``--site`` (a site profile; None: the shipped one)."""
    return _profile_option("--site", short, help)


def parallel_options(verb: str) -> Callable[[FC], FC]:
    """``--workers`` (local processes) and ``--scheduler`` (a dask address) of a
    bench; ``verb`` says what runs there."""

    def decorate(f: FC) -> FC:
        f = click.option(
            "--scheduler",
            default=None,
            metavar="ADDRESS",
            help=f"{verb} on an existing dask.distributed scheduler (tcp://host:port) instead.",
        )(f)
        return click.option(
            "--workers",
            default=1,
            show_default=True,
            type=click.IntRange(1, 64),
            help="Local processes.",
        )(f)

    return decorate


def recording_model_options(f: FC) -> FC:
    """``--tle --norad --site --telescope --mesh --materials``: what a recording's
    model needs beyond the recording (fit-curve, diagnose; defaults: the
    recording's metadata, else the shipped profiles)."""
    for deco in reversed(
        (
            click.option(
                "--tle", type=click.Path(dir_okay=False), default=None, help="TLE file (plain CSV)."
            ),
            click.option(
                "--norad",
                type=click.IntRange(1, 999_999_999),
                default=None,
                help="Object in --tle.",
            ),
            site_option(help="Site profile (default: the recording's)."),
            telescope_option(
                help="Telescope profile (default: the recording's, else the shipped one)."
            ),
            mesh_option(help="Mesh (default: the recording's, else the shipped CubeSat)."),
            materials_option(help="Material table (default: the recording's, else Table 2)."),
        )
    ):
        f = deco(f)
    return f


def swarm_options(f: FC) -> FC:
    """The particle-swarm settings ``--particles --iterations --c1 --c2 --w``."""
    options = (
        click.option("--particles", default=1000, show_default=True, type=count(2)),
        click.option("--iterations", default=100, show_default=True, type=count(1)),
        click.option(
            "--c1",
            default=0.5,
            show_default=True,
            type=number(0, 10),
            help="PSO cognitive parameter.",
        ),
        click.option(
            "--c2", default=0.3, show_default=True, type=number(0, 10), help="PSO social parameter."
        ),
        click.option(
            "--w", default=0.9, show_default=True, type=number(0, 2), help="PSO inertia weight."
        ),
    )
    # Applied last first, so that --help lists them in the order above.
    for option in reversed(options):
        f = option(f)
    return f


def _parse_physics(
    ctx: click.Context, param: click.Parameter, value: str | None
) -> tuple[EffectSetting, ...]:
    from rsolc.physics import parse_effects

    return parse_effects(value)


def physics_option(f: FC) -> FC:
    """``--physics TEXT``, parsed into a tuple of :class:`rsolc.physics.EffectSetting`."""
    return click.option(
        "--physics",
        "effects",
        metavar="TEXT",
        default=None,
        callback=_parse_physics,
        help=PHYSICS_HELP,
    )(f)


def baseline_physics_option(f: FC) -> FC:
    """``--physics BASELINE`` for diagnose: the baseline's effects (the others are
    the candidates)."""
    return click.option(
        "--physics",
        "effects",
        metavar="BASELINE",
        default=None,
        callback=_parse_physics,
        help="The baseline's effects (default: the paper's physics); the others are candidates. "
        + PHYSICS_HELP,
    )(f)


def maneuver_option(help: str) -> Callable[[FC], FC]:
    """``--maneuver auto|tumbling|stabilizing|accelerating|inactive`` (default auto)."""
    return click.option(
        "--maneuver",
        type=click.Choice(["auto", "tumbling", "stabilizing", "accelerating", "inactive"]),
        default="auto",
        show_default=True,
        help=help,
    )
