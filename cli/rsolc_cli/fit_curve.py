"""``rsolc fit-curve``: the attitude of one recorded light curve."""

from __future__ import annotations

from typing import TYPE_CHECKING

import click

from rsolc_cli.options import maneuver_option, physics_option
from rsolc_cli.outputs import emit_json, readable
from rsolc_cli.recording_front import (
    RecordingArgs,
    about_recording,
    maneuver_classes,
    read_problem,
    recording_command,
)

if TYPE_CHECKING:
    from rsolc.recordings import Recording


@click.command("fit-curve")
@recording_command(physics_option, "the result")
@maneuver_option("The class to fit; auto fits every class and ranks them by BIC.")
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write the best-fit expected curve as an ECSV recording.",
)
@click.option(
    "--plot",
    "plot_out",
    type=click.Path(dir_okay=False),
    default=None,
    help="Figure: recording, best fit, residuals / sigma (.png or .pdf).",
)
def fit_curve_cmd(
    args: RecordingArgs, maneuver: str, output: str | None, plot_out: str | None
) -> None:
    """Fit the simulation to one recorded light curve: attitude inversion.

    RECORDING is an ECSV written by rsolc (its metadata names the TLE, site,
    telescope, mesh and materials; the attitude it carries is never used) or a
    CSV with ISO-8601 UTC times plus --tle and --site. The model is the
    pipeline's expected counts with the engine's noise model; the search a
    particle swarm then PRAXIS, several swarms (docs/physics.md §20).

    \b
    Example:
      rsolc fit-curve curve.ecsv --maneuver tumbling --json fit.json --plot fit.png
      rsolc fit-curve track.csv --tle sat.tle --site site.toml --maneuver auto
      rsolc fit-curve curve.ecsv --maneuver tumbling --json - | jq .class
    """
    rec = args.checked_recording(output, plot=plot_out)
    with about_recording(args):
        _fit_curve(args, rec, maneuver, output, plot_out)


def _fit_curve(
    args: RecordingArgs, rec: Recording, maneuver: str, output: str | None, plot_out: str | None
) -> None:
    from rsolc.fit.curve import summary_line
    from rsolc.fit.search import fit_curve
    from rsolc.recordings import write_recording
    from rsolc.recordings.problem import fitted_recording

    problem = read_problem(args, rec)
    result, best = fit_curve(
        problem, maneuver_classes(maneuver), seed=args.seed, **args.fit_options()
    )
    say = readable(args.json_out)
    say(summary_line(result))
    emit_json(result, args.json_out)
    if output is not None or plot_out is not None:
        series, meta = fitted_recording(problem, best, rec.meta, result)
        if output is not None:
            write_recording(output, series, meta)
            say(f"wrote {output}")
        if plot_out is not None:
            from rsolc.plots.fit import plot_curve_fit

            sigma = series["sigma_dn"]
            plot_curve_fit(
                series["time_s"], problem.data.counts, series["counts"], sigma, result, plot_out
            )
            say(f"wrote {plot_out}")
