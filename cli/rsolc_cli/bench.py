"""Benchmarks of whole tasks: the ``rsolc bench`` group."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from rsolc_cli.options import (
    json_option,
    maneuver_option,
    materials_option,
    mesh_option,
    overwrite_option,
    parallel_options,
    quiet_option,
    search_options,
    seed_option,
)
from rsolc_cli.outputs import check_outputs, emit_json, readable, shipped_data, shipped_models


@click.group()
def bench() -> None:
    """Measure a task on simulated data with known truth.

    \b
    Example:
      rsolc bench fit-curve -n 20 --seed 5 --maneuver tumbling --workers 2
    """


@bench.command("fit-curve")
@click.option("-n", "n_curves", default=20, show_default=True, type=click.IntRange(1, 100_000))
@seed_option()
@maneuver_option("The class(es) each fit may choose from (auto: all, ranked by BIC).")
@parallel_options("Fit")
@search_options
@json_option("the results")
@click.option("--plot", "plot_out", type=click.Path(dir_okay=False), default=None)
@overwrite_option()
@quiet_option()
def bench_fit_curve_cmd(
    n_curves: int,
    seed: int,
    maneuver: str,
    workers: int,
    scheduler: str | None,
    swarms: int,
    particles: int,
    iterations: int,
    json_out: str | None,
    plot_out: str | None,
    overwrite: bool,
    quiet: bool,
) -> None:
    """Blind fits of N simulated recordings with known truth (fit-curve's targets).

    Curve i of `rsolc simulate --seed SEED` on the shipped defaults is fitted
    without its attitude and scored: omega0's relative error (median, 90th
    percentile, share within 5 %, share at a period alias), the class chosen
    against the truth beside the shipped CNN's on the same curves, chi2/dof
    and the time per fit.

    \b
    Example:
      rsolc bench fit-curve -n 20 --seed 5 --maneuver tumbling --workers 2 --json b.json
      rsolc bench fit-curve -n 200 --seed 5 --scheduler tcp://10.0.0.5:8786 --json -
    """
    _check_outputs(json_out, plot_out, scheduler, overwrite, shipped_models())
    from rsolc.bench.fit_curve import bench_fit_curve
    from rsolc.fit.curve import FORMS

    classes = list(FORMS) if maneuver == "auto" else [maneuver]

    def say(row: dict[str, object]) -> None:
        if not quiet:
            click.echo(
                f"  curve {row['index']}: {row['true_class']} -> {row['fit_class']}, "
                f"omega0 {row['true_omega0_deg_s']:.2f} -> {row['fit_omega0_deg_s']:.2f} deg/s, "
                f"chi2/dof {row['chi2_dof']:.2f} ({row['seconds']:.0f} s)",
                err=True,
            )

    result = bench_fit_curve(
        n_curves,
        seed,
        classes,
        workers=workers,
        swarms=swarms,
        particles=particles,
        iterations=iterations,
        scheduler=scheduler,
        on_result=say,
    )
    t = result["tumbling"]
    echo = readable(json_out)
    echo(
        f"{n_curves} fits: class accuracy {result['class_accuracy']:.1%}, chi2/dof median "
        f"{result['chi2_dof_median']:.2f} ({result['chi2_dof_within_0.9_1.1']:.0%} within "
        f"0.9-1.1), {result['seconds_per_fit_median']:.0f} s per fit"
    )
    echo(
        f"shipped CNN on the same curves: class accuracy {result['cnn_class_accuracy']:.1%} "
        f"(fit right where the CNN is wrong: {len(result['fit_right_cnn_wrong'])}, "
        f"the reverse: {len(result['cnn_right_fit_wrong'])})"
    )
    if t["curves"]:
        echo(
            f"tumbling ({t['curves']}): omega0 error median {t['omega0_rel_error_median']:.1%}, "
            f"p90 {t['omega0_rel_error_p90']:.1%}, within 5 % {t['share_within_5pct']:.0%}, "
            f"at an alias {t['share_at_alias']:.0%}"
        )
    emit_json(result, json_out)
    if plot_out is not None:
        from rsolc.plots.fit import plot_fit_bench

        plot_fit_bench(result, plot_out)
        echo(f"wrote {plot_out}")


@bench.command("diagnose")
@click.option("-n", "n_recordings", default=20, show_default=True, type=click.IntRange(1, 100_000))
@seed_option()
@click.option(
    "--attitude",
    type=click.Choice(["metadata", "fit"]),
    default="metadata",
    show_default=True,
    help="Keep each recording's true attitude, or fit it blind (fit-curve, its true class).",
)
@parallel_options("Diagnose")
@mesh_option(help="Satellite mesh of every recording (default: the 1.5U CubeSat).")
@materials_option()
@click.option(
    "--max-sun-altitude",
    "max_sun_altitude_deg",
    default=-12.0,
    show_default=True,
    type=click.FloatRange(-90.0, 0.0),
    help="Passes with the Sun below this altitude at the site, deg (the dataset's default).",
)
@search_options
@json_option("the results")
@click.option("--plot", "plot_out", type=click.Path(dir_okay=False), default=None)
@overwrite_option()
@quiet_option()
def bench_diagnose_cmd(
    n_recordings: int,
    seed: int,
    attitude: str,
    workers: int,
    scheduler: str | None,
    mesh: str | None,
    materials: str | None,
    max_sun_altitude_deg: float,
    swarms: int,
    particles: int,
    iterations: int,
    json_out: str | None,
    plot_out: str | None,
    overwrite: bool,
    quiet: bool,
) -> None:
    """Diagnose N recordings, each with one concealed effect, none, or a foreign one.

    Recording i carries, in turn, each registered effect, none, and a thin
    cloud (outside the registry), at a strength drawn from the effect's
    realistic range and kept only where it is invisible sample by sample yet
    detectable (docs/physics.md §22). Reports the confusion matrix, the false
    alarms on "none" with their 95 % interval, parameter recovery, chi2/dof
    after against the true model's, the located intervals' overlap (IoU) and
    identification against detectability.

    \b
    Example:
      rsolc bench diagnose -n 40 --seed 3 --workers 2 --json d.json --plot d.png
      rsolc bench diagnose -n 20 --seed 3 --mesh data/meshes/box_wing.obj --max-sun-altitude -6
      rsolc bench diagnose -n 200 --seed 3 --attitude fit --scheduler tcp://10.0.0.5:8786
    """
    _check_outputs(json_out, plot_out, scheduler, overwrite, (mesh, materials))
    from rsolc.bench.diagnose import bench_diagnose

    def say(row: dict[str, object]) -> None:
        if quiet:
            return
        if not row["concealed"]:
            click.echo(
                f"  recording {row['index']}: {row['case']}: no draw in {-int(row['attempts'])} "  # type: ignore[call-overload]
                "was concealed and detectable (left out)",
                err=True,
            )
            return
        click.echo(
            f"  recording {row['index']}: {row['case']} -> {row['diagnosed']}, "
            f"detectability {row['detectability']:.0f}, chi2/dof "
            f"{row['chi2_dof_before']:.2f} -> {row['chi2_dof_after']:.2f} "
            f"({row['seconds']:.0f} s)",
            err=True,
        )

    result = bench_diagnose(
        n_recordings,
        seed,
        attitude=attitude,
        workers=workers,
        scheduler=scheduler,
        search=(swarms, particles, iterations),
        mesh=mesh,
        materials=materials,
        max_sun_altitude_deg=max_sun_altitude_deg,
        on_result=say,
    )
    echo = readable(json_out)
    for line in _diagnose_summary(result):
        echo(line)
    emit_json(result, json_out)
    if plot_out is not None:
        from rsolc.plots.diagnose import plot_diagnose_bench

        plot_diagnose_bench(result, plot_out)
        echo(f"wrote {plot_out}")


def _diagnose_summary(result: dict[str, Any]) -> list[str]:
    """bench diagnose's readable summary."""
    out = []
    for name, c in result["per_case"].items():
        acc = "n/a" if c["accuracy"] is None else f"{c['accuracy']:.0%}"
        out.append(
            f"{name:<16} {c['correct']}/{c['concealed']} identified ({acc}) of "
            f"{c['recordings']} recordings"
        )
    fa, ci = result["false_alarm_rate_none"], result["false_alarm_rate_none_95"]
    if fa is not None:
        out.append(f"false alarms on none: {fa:.0%} (95 % interval {ci[0]:.0%}-{ci[1]:.0%})")
    if result["seconds_per_diagnosis_median"] is not None:
        out.append(f"{result['seconds_per_diagnosis_median']:.0f} s per diagnosis (median)")
    return out


def _check_outputs(
    json_out: str | None,
    plot_out: str | None,
    scheduler: str | None,
    overwrite: bool,
    inputs: tuple[str | Path | None, ...],
) -> None:
    """A bench's outputs (none of ``inputs`` nor the shipped files it simulates
    from) and scheduler are usable, before any work."""
    from rsolc.fileio import check_distinct_outputs

    if json_out != "-":
        check_distinct_outputs(json_out, plot_out)
    if scheduler is not None:
        from rsolc_cli.simulate import check_scheduler

        check_scheduler(scheduler)
    check_outputs(json_out, plot=plot_out, inputs=(*inputs, *shipped_data()), overwrite=overwrite)
