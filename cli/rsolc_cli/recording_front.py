"""The front end shared by the commands that take one recording (fit-curve,
diagnose): their common options, gathered into one :class:`RecordingArgs`, and
the step from the recording to its fit problem."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

import click

from rsolc_cli.options import (
    json_option,
    overwrite_option,
    recording_model_options,
    search_options,
    seed_option,
    track_options,
)
from rsolc_cli.outputs import check_outputs

if TYPE_CHECKING:
    from rsolc.fit.curve import CurveProblem
    from rsolc.physics import EffectSetting
    from rsolc.recordings import Recording

FC = TypeVar("FC", bound=Callable[..., Any])


@dataclass(frozen=True)
class RecordingArgs:
    """What every recording command is given besides its own options."""

    recording: str
    track: str | None
    channel: int | None
    tle: str | None
    norad: int | None
    site: str | None
    telescope: str | None
    mesh: str | None
    materials: str | None
    effects: tuple[EffectSetting, ...]
    swarms: int
    particles: int
    iterations: int
    seed: int
    json_out: str | None
    overwrite: bool

    def inputs(self) -> tuple[str | None, ...]:
        """The files read: no output may be one of them."""
        return (self.recording, self.tle, self.site, self.telescope, self.mesh, self.materials)

    def check_outputs(self, *outputs: str | None, plot: str | None) -> None:
        """``--json``, the other outputs and the figure, before any work."""
        check_outputs(
            self.json_out, *outputs, plot=plot, inputs=self.inputs(), overwrite=self.overwrite
        )

    def fit_options(self) -> dict[str, Any]:
        """The search as fit_curve's keywords (``swarms``, ``swarm``)."""
        from rsolc.fit.swarm import SwarmSettings

        return {
            "swarms": self.swarms,
            "swarm": SwarmSettings(particles=self.particles, iterations=self.iterations),
        }


#: The options gathered into RecordingArgs (its fields).
_FIELDS = tuple(RecordingArgs.__dataclass_fields__)


def recording_command(physics: Callable[[FC], FC], json_what: str) -> Callable[[FC], FC]:
    """RECORDING, ``--physics`` (``physics``: its decorator), ``--tle --norad
    --site --telescope --mesh --materials``, the search, ``--seed``, ``--json``
    (``json_what``: what it writes), ``--track --channel`` and ``--overwrite``:
    the command gets them as one :class:`RecordingArgs`, parameter ``args``."""

    def decorate(f: FC) -> FC:
        @functools.wraps(f)
        def command(**params: Any) -> Any:
            args = RecordingArgs(**{name: params.pop(name) for name in _FIELDS})
            return f(args, **params)

        deco: Callable[[Any], Any]
        for deco in reversed(
            (
                click.argument("recording", type=click.Path(dir_okay=False)),
                physics,
                recording_model_options,
                search_options,
                seed_option(),
                json_option(json_what),
                track_options,
                overwrite_option(),
            )
        ):
            command = deco(command)
        return command  # type: ignore[return-value]

    return decorate


def warn(text: str) -> None:
    """A warning on stderr."""
    click.echo(f"rsolc: warning: {text}", err=True)


def read_problem(args: RecordingArgs) -> tuple[Recording, CurveProblem]:
    """The recording and its fit problem (warnings on stderr)."""
    from rsolc.recordings import read_recording
    from rsolc.recordings.problem import problem_from_recording

    rec = read_recording(args.recording, track=args.track, channel=args.channel)
    problem = problem_from_recording(
        rec,
        tle=args.tle,
        norad=args.norad,
        site=args.site,
        telescope=args.telescope,
        mesh=args.mesh,
        materials=args.materials,
        effects=args.effects,
        warn=warn,
    )
    return rec, problem


def maneuver_classes(maneuver: str) -> list[str]:
    """``--maneuver``'s classes: every one for auto."""
    from rsolc.fit.curve import FORMS

    return list(FORMS) if maneuver == "auto" else [maneuver]
