"""``rsolc fit-brdf``: Beard–Maxwell reflectance parameters from BRDF measurements."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import click

from rsolc_cli.options import (
    MAX_COUNT,
    json_option,
    overwrite_option,
    quiet_option,
    seed_option,
    swarm_options,
)
from rsolc_cli.outputs import JsonCommand, check_outputs, emit_json, readable, to_stdout

if TYPE_CHECKING:
    from rsolc.fit.brdf import FitBounds, FitResult, FitSettings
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


@click.command("fit-brdf", cls=JsonCommand)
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
@json_option("the result", legacy_flag=True)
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
    json_out: str | None,
    quiet: bool,
) -> None:
    """Fit Beard–Maxwell parameters to BRDF measurements: PSO, then PRAXIS.

    MEASUREMENTS is a standard CSV (theta_i,phi_i,theta_r,phi_r,brdf[,weight])
    or a LUMOS lab file (docs/formats.md).

    \b
    Example:
      rsolc fit-brdf data/brdf/synthetic_aluminum.csv -o aluminum.json --seed 1
      rsolc fit-brdf scan.txt --format lumos --drop-bad --runs 20 --runs-plot runs.png
      rsolc fit-brdf data/brdf/synthetic_aluminum.csv --json - --seed 1 | jq .rmse_powell
    """
    check_outputs(output, json_out, plot=runs_plot, inputs=(measurements,), overwrite=overwrite)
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
    results = _fit_runs(meas, settings, runs, seed, verbose=not quiet and not to_stdout(json_out))
    best = best_run(results)
    doc = best.to_json()
    doc["dropped_rows"] = meas.dropped
    if runs > 1:
        doc["runs"] = [{**r.to_json(), "settings": None} for r in results]
    _require_finite(doc, measurements)
    if output is not None:
        from rsolc.reports import write_json

        write_json(doc, output)
    if runs_plot is not None:
        from rsolc.plots.brdf import plot_fit_runs

        plot_fit_runs(results, runs_plot, title=f"{Path(measurements).name}: {runs} runs")
    say = readable(json_out)
    say(
        f"Beard–Maxwell fit of {measurements}: {best.n_measurements} measurements, "
        f"{space} space, seed {seed}, run {best.run} of {runs}"
    )
    _echo_fit(best, say)
    for written in (output, runs_plot):
        if written is not None:
            say(f"wrote {written}")
    emit_json(doc, json_out)


def _require_finite(doc: dict[str, object], measurements: str) -> None:
    """A NaN or infinite value is an error, not a ``null`` material parameter."""
    from rsolc.errors import InputError

    try:
        json.dumps(doc, allow_nan=False)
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


def _echo_fit(best: FitResult, say: Callable[[str], None]) -> None:
    """The fitted parameters and the fit's errors, one per line."""
    m = best.metrics["powell"]
    for name, value in zip(
        ("n", "k", "σ", "ψ", "Ω", "B", "ρ_D", "ρ_V"), best.material.to_array(), strict=True
    ):
        say(f"  {name:<6}{value:>12.5g}")
    say(f"  RMSE after PSO      {best.rmse_pso:>10.4g} sr^-1 (Eq. 8, linear)")
    say(f"  RMSE after Powell   {best.rmse_powell:>10.4g} sr^-1")
    say(f"  log-space RMSE      {m['rmse_log']:>10.4g}")
    say(f"  median rel. error   {m['median_relative_error']:>10.4g}")
