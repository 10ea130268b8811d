"""The front end shared by the commands that take one recording (fit-curve,
diagnose): their common options, gathered into one :class:`RecordingArgs`, and
the step from the recording to its fit problem."""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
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
from rsolc_cli.outputs import check_outputs, shipped_data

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

    def inputs(self) -> tuple[str | Path | None, ...]:
        """The files read besides those the recording names: the recording, the
        option files and the shipped ones they stand in for."""
        return (
            self.recording,
            self.tle,
            self.site,
            self.telescope,
            self.mesh,
            self.materials,
            *shipped_data(),
        )

    def checked_recording(self, *outputs: str | None, plot: str | None) -> Recording:
        """The recording, its outputs (``--json``, the others, the figure) checked
        against every input before any work: against the option files before
        the recording is read, then against every file its metadata names."""
        from rsolc.fileio import NamedInput
        from rsolc.recordings import read_recording
        from rsolc.recordings.problem import named_files

        # First without the figure's suffix: an input the metadata names is told
        # as one, not as a figure of the wrong kind.
        check_outputs(self.json_out, *outputs, plot, inputs=self.inputs(), overwrite=self.overwrite)
        rec = read_recording(self.recording, track=self.track, channel=self.channel)
        named = tuple(
            NamedInput(path, f"{self.recording}: meta.{key}.path")
            for key, path in named_files(rec.meta)
        )
        check_outputs(
            self.json_out,
            *outputs,
            plot=plot,
            inputs=(*self.inputs(), *named),
            overwrite=self.overwrite,
        )
        return rec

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


@contextlib.contextmanager
def about_recording(args: RecordingArgs) -> Iterator[None]:
    """An error of the block that names no file of its own names the recording
    (its metadata's attitude, too few samples, the satellite below the site)."""
    from rsolc.errors import InputError

    try:
        yield
    except InputError as exc:
        if exc.path is not None:
            raise
        raise InputError(exc.message, path=args.recording, key=exc.key) from None


def read_problem(args: RecordingArgs, rec: Recording) -> CurveProblem:
    """The recording's fit problem (warnings on stderr)."""
    from rsolc.recordings.problem import problem_from_recording

    return problem_from_recording(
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


def maneuver_classes(maneuver: str) -> list[str]:
    """``--maneuver``'s classes: every one for auto."""
    from rsolc.fit.curve import FORMS

    return list(FORMS) if maneuver == "auto" else [maneuver]
