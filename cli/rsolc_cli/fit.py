"""Fitting: ``rsolc fit-brdf`` (reflectance models) and ``rsolc fit-curve`` (attitude)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import click

from rsolc_cli.options import (
    MAX_COUNT,
    baseline_physics_option,
    json_option,
    maneuver_option,
    overwrite_option,
    physics_option,
    quiet_option,
    recording_model_options,
    search_options,
    seed_option,
    swarm_options,
    track_options,
)

if TYPE_CHECKING:
    from rsolc.fit.brdf import FitBounds, FitResult, FitSettings
    from rsolc.fit.curve import CurveProblem
    from rsolc.physics import EffectSetting
    from rsolc.recordings.recording import Recording
    from rsolc.reflectance.measurements import BrdfMeasurements


#: The widest search box --bound may ask for, per parameter: the values a
#: material table accepts (rsolc.reflectance.materials), so that every fit
#: stays finite and its JSON loads as a material.
BOUND_LIMITS: dict[str, tuple[float, float]] = {
    "n": (0.0, 1e3),
    "k": (0.0, 1e3),
    "sigma": (0.0, 1e3),
    "psi": (0.0, 1e3),
    "omega": (0.0, 1e3),
    "B": (0.0, 1e6),
    "rho_d": (0.0, 1e3),
    "rho_v": (0.0, 1e3),
}


def _parse_bound(text: str) -> tuple[str, float, float]:
    from rsolc.errors import InputError
    from rsolc.reflectance.materials import PARAMETER_NAMES

    try:
        name, rng = text.split("=", 1)
        lo, hi = (float(v) for v in rng.split(":", 1))
    except ValueError:
        raise InputError(
            f"--bound {text!r}: expected NAME=LOWER:UPPER, e.g. sigma=0.001:1"
        ) from None
    if name not in PARAMETER_NAMES:
        raise InputError(
            f"--bound {text!r}: unknown parameter; expected one of {', '.join(PARAMETER_NAMES)}"
        )
    least, most = BOUND_LIMITS[name]
    if lo < least or hi > most:
        raise InputError(
            f"--bound {text!r}: bounds of {name} must lie in [{least:g}, {most:g}] "
            "(the values a material table accepts)"
        )
    return name, lo, hi


@click.command("fit-brdf")
@click.argument("measurements", type=click.Path(dir_okay=False))
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write the fitted material as JSON (usable in a material table).",
)
@click.option(
    "--format",
    "fmt",
    type=click.Choice(["auto", "csv", "lumos"]),
    default="auto",
    show_default=True,
    help="Input format (auto-detected by default).",
)
@click.option(
    "--drop-bad",
    is_flag=True,
    help="Drop and count bad rows (non-finite, zenith >= 90, negative) instead of failing.",
)
@click.option(
    "--space",
    type=click.Choice(["log", "linear"]),
    default="log",
    show_default=True,
    help="Residual space: squared error of ln(rho), or the paper's Eq. 8.",
)
@swarm_options
@click.option(
    "--bounds",
    "bounds_name",
    type=click.Choice(["default", "paper"]),
    default="default",
    show_default=True,
    help="Search box: rsolc's (glossy-capable) or the paper's.",
)
@click.option(
    "--bound",
    "bound_overrides",
    multiple=True,
    metavar="NAME=LO:HI",
    help="Override one parameter's bounds (repeatable).",
)
@click.option("--no-refine", is_flag=True, help="Skip the PRAXIS refinement.")
@seed_option()
@click.option(
    "--runs",
    default=1,
    show_default=True,
    type=click.IntRange(1, MAX_COUNT),
    help="Independent swarms (paper Fig. 5); the best is kept.",
)
@click.option(
    "--runs-plot",
    type=click.Path(dir_okay=False),
    default=None,
    help="With --runs > 1: kernel densities of n and k (PNG/PDF).",
)
@overwrite_option()
@json_option(help="Print the result as JSON.")
@quiet_option()
def fit_brdf(
    measurements: str,
    output: str | None,
    fmt: str,
    drop_bad: bool,
    space: str,
    particles: int,
    iterations: int,
    c1: float,
    c2: float,
    w: float,
    bounds_name: str,
    bound_overrides: tuple[str, ...],
    no_refine: bool,
    seed: int,
    runs: int,
    runs_plot: str | None,
    overwrite: bool,
    as_json: bool,
    quiet: bool,
) -> None:
    """Fit Beard–Maxwell parameters to BRDF measurements: PSO, then PRAXIS.

    MEASUREMENTS is a standard CSV (theta_i,phi_i,theta_r,phi_r,brdf[,weight])
    or a LUMOS lab file (docs/formats.md).

    \b
    Example:
      rsolc fit-brdf data/brdf/synthetic_aluminum.csv -o aluminum.json --seed 1
      rsolc fit-brdf scan.txt --format lumos --drop-bad --runs 20 --runs-plot runs.png
    """
    _check_outputs(measurements, output, runs_plot, overwrite)
    from rsolc.fileio import atomic_output
    from rsolc.fit.brdf import FitSettings, best_run
    from rsolc.reflectance.measurements import read_measurements

    bounds = _bounds(bounds_name, bound_overrides)
    meas = read_measurements(measurements, fmt=fmt, drop_bad=drop_bad)
    settings = FitSettings(
        particles=particles,
        iterations=iterations,
        c1=c1,
        c2=c2,
        w=w,
        space=space,
        bounds=bounds,
        refine=not no_refine,
    )
    results = _fit_runs(meas, settings, runs, seed, verbose=not quiet and not as_json)
    best = best_run(results)
    doc = best.to_json()
    doc["dropped_rows"] = meas.dropped
    if runs > 1:
        doc["runs"] = [{**r.to_json(), "settings": None} for r in results]
    text = _finite_json(doc, measurements)
    if output is not None:
        with atomic_output(output) as tmp:
            tmp.write_text(text + "\n", encoding="utf-8")
    if runs_plot is not None:
        from rsolc.plots.brdf import plot_fit_runs

        plot_fit_runs(results, runs_plot, title=f"{Path(measurements).name}: {runs} runs")
    if as_json:
        click.echo(text)
        return
    click.echo(
        f"Beard–Maxwell fit of {measurements}: {best.n_measurements} measurements, "
        f"{space} space, seed {seed}, run {best.run} of {runs}"
    )
    _echo_fit(best)
    for written in (output, runs_plot):
        if written is not None:
            click.echo(f"wrote {written}")


def _check_outputs(
    measurements: str, output: str | None, runs_plot: str | None, overwrite: bool
) -> None:
    """Both outputs are writable, new (or --overwrite), distinct and not the input."""
    from rsolc.fileio import check_distinct_outputs, check_output, check_plot_suffix

    check_distinct_outputs(output, runs_plot)
    for path in (output, runs_plot):
        if path is not None:
            check_output(path, overwrite=overwrite, inputs=(measurements,))
    if runs_plot is not None:
        check_plot_suffix(runs_plot)


def _finite_json(doc: dict[str, object], measurements: str) -> str:
    """The result as JSON; a NaN or infinite value is an error, not ``NaN`` in a file."""
    from rsolc.errors import InputError

    try:
        return json.dumps(doc, indent=2, allow_nan=False)
    except ValueError:
        raise InputError(
            "the fit gave NaN or infinite values (measurements or weights too extreme?)",
            path=measurements,
        ) from None


def _fit_runs(
    meas: BrdfMeasurements, settings: FitSettings, runs: int, seed: int, *, verbose: bool
) -> list[FitResult]:
    """Every run's fit; verbose: with the input's notes and a progress bar on stderr."""
    from rsolc.fit.brdf import fit_runs

    if not verbose:
        return fit_runs(meas, settings, runs, seed=seed)
    for note in meas.notes:
        click.echo(f"note: {note}", err=True)
    for why, count in meas.dropped.items():
        click.echo(f"dropped {count} rows: {why}", err=True)
    if runs == 1:
        return fit_runs(meas, settings, runs, seed=seed)
    with click.progressbar(length=runs, label="fitting", file=sys.stderr) as bar:
        return fit_runs(meas, settings, runs, seed=seed, on_run=lambda _: bar.update(1))


def _bounds(bounds_name: str, bound_overrides: tuple[str, ...]) -> FitBounds:
    """The search box: the named one with each --bound override applied."""
    from rsolc.fit.brdf import DEFAULT_BOUNDS, PAPER_BOUNDS

    bounds = PAPER_BOUNDS if bounds_name == "paper" else DEFAULT_BOUNDS
    for text in bound_overrides:
        name, lo, hi = _parse_bound(text)
        bounds = bounds.with_bound(name, lo, hi)
    return bounds


def _echo_fit(best: FitResult) -> None:
    """The fitted parameters and the fit's errors, one per line."""
    m = best.metrics["powell"]
    for name, value in zip(
        ("n", "k", "σ", "ψ", "Ω", "B", "ρ_D", "ρ_V"), best.material.to_array(), strict=True
    ):
        click.echo(f"  {name:<6}{value:>12.5g}")
    click.echo(f"  RMSE after PSO      {best.rmse_pso:>10.4g} sr^-1 (Eq. 8, linear)")
    click.echo(f"  RMSE after Powell   {best.rmse_powell:>10.4g} sr^-1")
    click.echo(f"  log-space RMSE      {m['rmse_log']:>10.4g}")
    click.echo(f"  median rel. error   {m['median_relative_error']:>10.4g}")


@click.command("fit-curve")
@click.argument("recording", type=click.Path(dir_okay=False))
@maneuver_option("The class to fit; auto fits every class and ranks them by BIC.")
@physics_option
@recording_model_options
@search_options
@seed_option()
@click.option(
    "--json",
    "json_out",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write the result as JSON.",
)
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
@track_options
@overwrite_option()
def fit_curve_cmd(
    recording: str,
    maneuver: str,
    effects: tuple[EffectSetting, ...],
    tle: str | None,
    norad: int | None,
    site: str | None,
    telescope: str | None,
    mesh: str | None,
    materials: str | None,
    swarms: int,
    particles: int,
    iterations: int,
    seed: int,
    json_out: str | None,
    output: str | None,
    plot_out: str | None,
    track: str | None,
    channel: int | None,
    overwrite: bool,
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
    """
    _check_curve_outputs(recording, json_out, output, plot_out, overwrite=overwrite)
    from rsolc.fileio import atomic_output
    from rsolc.fit.curve import FORMS, fit_curve, summary_line
    from rsolc.fit.swarm import SwarmSettings
    from rsolc.recordings.problem import fitted_recording
    from rsolc.recordings.recording import write_recording

    rec, problem = _recording_problem(
        recording, track, channel, tle, norad, site, telescope, mesh, materials, effects
    )
    classes = list(FORMS) if maneuver == "auto" else [maneuver]
    result, best = fit_curve(
        problem,
        classes,
        seed=seed,
        swarms=swarms,
        swarm=SwarmSettings(particles=particles, iterations=iterations),
    )
    click.echo(summary_line(result))
    if json_out is not None:
        text = _finite_json(result, recording)
        with atomic_output(json_out) as tmp:
            tmp.write_text(text + "\n", encoding="utf-8")
        click.echo(f"wrote {json_out}")
    if output is not None or plot_out is not None:
        series, meta = fitted_recording(problem, best, rec.meta, result)
        if output is not None:
            write_recording(output, series, meta)
            click.echo(f"wrote {output}")
        if plot_out is not None:
            from rsolc.plots.fit import plot_curve_fit

            sigma = series["sigma_dn"]
            plot_curve_fit(
                series["time_s"], problem.data.counts, series["counts"], sigma, result, plot_out
            )
            click.echo(f"wrote {plot_out}")


def _check_curve_outputs(recording: str, *outputs: str | None, overwrite: bool) -> None:
    """The outputs are writable, new (or --overwrite), distinct and not the input;
    a plot's suffix is one matplotlib writes (the last output is the plot)."""
    from rsolc.fileio import check_distinct_outputs, check_output, check_plot_suffix

    check_distinct_outputs(*outputs)
    for path in outputs:
        if path is not None:
            check_output(path, overwrite=overwrite, inputs=(recording,))
    if outputs[-1] is not None:
        check_plot_suffix(outputs[-1])


def _recording_problem(
    recording: str,
    track: str | None,
    channel: int | None,
    tle: str | None,
    norad: int | None,
    site: str | None,
    telescope: str | None,
    mesh: str | None,
    materials: str | None,
    effects: tuple[EffectSetting, ...],
) -> tuple[Recording, CurveProblem]:
    """The recording and its fit problem (warnings on stderr)."""
    from rsolc.recordings.problem import problem_from_recording
    from rsolc.recordings.recording import read_recording

    rec = read_recording(recording, track=track, channel=channel)
    problem = problem_from_recording(
        rec,
        tle=tle,
        norad=norad,
        site=site,
        telescope=telescope,
        mesh=mesh,
        materials=materials,
        effects=effects,
        warn=lambda text: click.echo(f"rsolc: warning: {text}", err=True),
    )
    return rec, problem


@click.command("diagnose")
@click.argument("recording", type=click.Path(dir_okay=False))
@baseline_physics_option
@click.option(
    "--attitude",
    type=click.Choice(["fit", "metadata"]),
    default="fit",
    show_default=True,
    help="Fit the attitude (fit-curve), or start from and keep the one the recording carries.",
)
@maneuver_option("With --attitude fit: the class(es) the baseline fit may choose from.")
@recording_model_options
@search_options
@seed_option()
@click.option(
    "--json", "json_out", type=click.Path(dir_okay=False), default=None, help="Write the report."
)
@click.option(
    "--plot",
    "plot_out",
    type=click.Path(dir_okay=False),
    default=None,
    help="Figure: fits, residuals before and after, the covariate (.png or .pdf).",
)
@track_options
@overwrite_option()
@quiet_option()
def diagnose_cmd(
    recording: str,
    effects: tuple[EffectSetting, ...],
    attitude: str,
    maneuver: str,
    tle: str | None,
    norad: int | None,
    site: str | None,
    telescope: str | None,
    mesh: str | None,
    materials: str | None,
    swarms: int,
    particles: int,
    iterations: int,
    seed: int,
    json_out: str | None,
    plot_out: str | None,
    track: str | None,
    channel: int | None,
    overwrite: bool,
    quiet: bool,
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
    """
    _check_curve_outputs(recording, json_out, plot_out, overwrite=overwrite)
    from rsolc.diagnosis import diagnose, summary_lines
    from rsolc.fileio import atomic_output
    from rsolc.fit.curve import FORMS
    from rsolc.fit.swarm import SwarmSettings
    from rsolc.recordings.problem import recording_attitude

    rec, problem = _recording_problem(
        recording, track, channel, tle, norad, site, telescope, mesh, materials, effects
    )
    given = recording_attitude(rec.meta) if attitude == "metadata" else (None, None, None)

    def say(entry: dict[str, object]) -> None:
        if not quiet:
            click.echo(
                f"  round {entry['round']}: {entry['name']:<36} "
                f"delta-BIC {entry['delta_bic']:9.1f}",
                err=True,
            )

    report, arrays = diagnose(
        problem,
        attitude=attitude,
        maneuver=given[0],
        axis=given[1],
        initial=given[2],
        classes=list(FORMS) if maneuver == "auto" else [maneuver],
        seed=seed,
        fit_options={
            "swarms": swarms,
            "swarm": SwarmSettings(particles=particles, iterations=iterations),
        },
        on_candidate=say,
    )
    for text in report["warnings"]:
        click.echo(f"rsolc: warning: {text}", err=True)
    for line in summary_lines(report):
        click.echo(line)
    if json_out is not None:
        text = _finite_json(report, recording)
        with atomic_output(json_out) as tmp:
            tmp.write_text(text + "\n", encoding="utf-8")
        click.echo(f"wrote {json_out}")
    if plot_out is not None:
        from rsolc.plots.diagnose import plot_diagnosis

        plot_diagnosis(report, arrays, plot_out)
        click.echo(f"wrote {plot_out}")
