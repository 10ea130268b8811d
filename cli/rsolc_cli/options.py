"""Options shared by several commands, one definition each.

Each is a decorator like ``click.option``; those whose help differs between
commands take it as a parameter. Nothing here imports more than click at
module level, so ``rsolc --help`` stays instant.
"""

from __future__ import annotations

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


def json_option(help: str = "Print the results as JSON.") -> Callable[[FC], FC]:
    """``--json`` (flag, parameter ``as_json``)."""
    return click.option("--json", "as_json", is_flag=True, help=help)


def seed_option(help: str | None = None) -> Callable[[FC], FC]:
    """``--seed`` (integer >= 0, default 0)."""
    return click.option("--seed", default=0, show_default=True, type=click.IntRange(0), help=help)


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


def swarm_options(f: FC) -> FC:
    """The particle-swarm settings ``--particles --iterations --c1 --c2 --w``."""
    options = (
        click.option("--particles", default=1000, show_default=True, type=click.IntRange(2)),
        click.option("--iterations", default=100, show_default=True, type=click.IntRange(1)),
        click.option("--c1", default=0.5, show_default=True, help="PSO cognitive parameter."),
        click.option("--c2", default=0.3, show_default=True, help="PSO social parameter."),
        click.option("--w", default=0.9, show_default=True, help="PSO inertia weight."),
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
