"""``rsolc diagnose``: the physics a recording shows and the model lacks."""

from __future__ import annotations

from typing import TYPE_CHECKING

import click

from rsolc_cli.options import baseline_physics_option, maneuver_option, quiet_option
from rsolc_cli.outputs import emit_json, readable
from rsolc_cli.recording_front import (
    RecordingArgs,
    about_recording,
    maneuver_classes,
    read_problem,
    recording_command,
    warn,
)

if TYPE_CHECKING:
    from rsolc.diagnosis.report import CandidateTrial
    from rsolc.recordings import Recording


@click.command("diagnose")
@recording_command(baseline_physics_option, "the report")
@click.option(
    "--attitude",
    type=click.Choice(["fit", "metadata"]),
    default="fit",
    show_default=True,
    help="Fit the attitude (fit-curve), or start from and keep the one the recording carries.",
)
@maneuver_option("With --attitude fit: the class(es) the baseline fit may choose from.")
@click.option(
    "--plot",
    "plot_out",
    type=click.Path(dir_okay=False),
    default=None,
    help="Figure: fits, residuals before and after, the covariate (.png or .pdf).",
)
@quiet_option()
def diagnose_cmd(
    args: RecordingArgs, attitude: str, maneuver: str, plot_out: str | None, quiet: bool
) -> None:
    """Find where the model and a recording disagree, name the missing physics,
    model it and show the fit improve (docs/physics.md §22).

    The baseline (the paper's physics, or --physics) is fitted; the normalised
    residuals are searched for intervals that depart from the noise model and
    ranked against covariates; every registered effect not in the baseline and
    each uncertain baseline parameter (extinction, r0, sky brightness, BRDF
    scales) is refitted and accepted when it lowers the BIC by more than 10 —
    and by more than a generic local bump does — repeatedly. A mismatch the
    bump explains better is an anomaly: reported, unexplained, never named.

    \b
    Example:
      rsolc diagnose curve.ecsv --attitude metadata --json report.json --plot report.png
      rsolc diagnose track.csv --tle sat.tle --site site.toml --maneuver tumbling
      rsolc diagnose curve.ecsv --attitude metadata -q --json - | jq .chi2_dof_after
    """
    rec = args.checked_recording(plot=plot_out)
    with about_recording(args):
        _diagnose(args, rec, attitude, maneuver, plot_out, quiet)


def _diagnose(
    args: RecordingArgs,
    rec: Recording,
    attitude: str,
    maneuver: str,
    plot_out: str | None,
    quiet: bool,
) -> None:
    from rsolc.diagnosis import diagnose, summary_lines
    from rsolc.recordings import recording_attitude

    problem = read_problem(args, rec)
    given = recording_attitude(rec.meta) if attitude == "metadata" else (None, None, None)

    def say_candidate(entry: CandidateTrial) -> None:
        if not quiet:
            click.echo(
                f"  round {entry.round}: {entry.name:<36} delta-BIC {entry.delta_bic:9.1f}",
                err=True,
            )

    report, arrays = diagnose(
        problem,
        attitude=attitude,
        maneuver=given[0],
        axis=given[1],
        initial=given[2],
        classes=maneuver_classes(maneuver),
        seed=args.seed,
        fit_options=args.fit_options(),
        on_candidate=say_candidate,
    )
    for text in report.warnings:
        warn(text)
    say = readable(args.json_out)
    for line in summary_lines(report):
        say(line)
    emit_json(report, args.json_out)
    if plot_out is not None:
        from rsolc.plots.diagnose import plot_diagnosis

        plot_diagnosis(report, arrays, plot_out)
        say(f"wrote {plot_out}")
