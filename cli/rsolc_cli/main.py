"""Entry point of the ``rsolc`` command.

Commands parse, call the library and print. Heavy imports (numpy, the
engine) happen inside the commands so that ``rsolc --help`` is instant.
Every :class:`rsolc.errors.InputError` reaches the user through
:func:`main` as one line on stderr and exit status 2.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import click

from rsolc._version import __version__


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="rsolc")
def cli() -> None:
    """Simulate, fit and diagnose ground-telescope light curves of satellites.

    \b
    Example:
      rsolc demo --curves 8 --seed 1
    """


@cli.command()
@click.option(
    "--curves",
    "-n",
    default=40,
    show_default=True,
    type=click.IntRange(4, 10_000),
    help="Number of curves (the four classes in turn).",
)
@click.option(
    "--seed",
    default=0,
    show_default=True,
    type=click.IntRange(0),
    help="Seed; curve i's draws depend only on (seed, i).",
)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False),
    default="out/demo",
    show_default=True,
    help="Where the dataset, figures and recording go.",
)
@click.option("--workers", default=2, show_default=True, type=click.IntRange(1))
@click.option(
    "--cache-dir",
    type=click.Path(file_okay=False),
    default=None,
    help="Pass-catalogue cache (default $RSOLC_CACHE_DIR or ~/.cache/rsolc).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
def demo(
    curves: int, seed: int, out_dir: str, workers: int, cache_dir: str | None, as_json: bool
) -> None:
    """The main job: a small labelled dataset on the shipped defaults, and its plots.

    Simulates the shipped 1.5U CubeSat on CryoSat-2 passes over Atlanta in
    2015 (telescope, site and materials as shipped), writes the dataset, an
    overview figure, one figure per class and an ECSV recording, and prints
    a table of the curves and where the files are.

    \b
    Example:
      rsolc demo --curves 40 --seed 0 --out out/demo
    """
    from rsolc.demo import run_demo

    say = None if as_json else (lambda msg: click.echo(msg, err=True))
    result = run_demo(
        out_dir, n_curves=curves, seed=seed, workers=workers, cache_dir=cache_dir, say=say
    )
    if as_json:
        click.echo(
            json.dumps(
                {"curves": [r.as_dict() for r in result.rows], "files": result.files}, indent=2
            )
        )
        return
    click.echo(
        f"{'#':>3} {'class':<13}{'maneuver':<23}{'w0 deg/s':>9}{'max el':>8}"
        f"{'peak SNR':>10}{'peaks':>6}{'med DC':>9}  split  predicted (p)"
    )
    for r in result.rows:
        click.echo(
            f"{r.index:>3} {r.label:<13}{r.kind:<23}{r.omega0_deg_s:>9.1f}"
            f"{r.max_elevation_deg:>8.1f}{r.peak_snr:>10.1f}{r.magnitude_peaks:>6d}"
            f"{r.median_counts:>9.0f}  {r.split:<5}  {r.predicted} ({r.p_predicted:.2f})"
        )
    correct = sum(r.predicted == r.label for r in result.rows)
    click.echo(f"shipped model: {correct} of {len(result.rows)} curves classified correctly")
    click.echo("files:")
    for name, path in result.files.items():
        click.echo(f"  {name:<22}{path}")


@cli.command("mesh-info")
@click.argument("mesh", type=click.Path(dir_okay=False))
@click.option(
    "--materials",
    "-m",
    type=click.Path(dir_okay=False),
    default=None,
    help="Material table (default: the shipped one).",
)
@click.option(
    "--scale",
    default=1.0,
    show_default=True,
    type=float,
    help="File units to metres (0.001 for millimetres).",
)
@click.option(
    "--default-material", default=None, help="Material for faces that name none (STL, PLY)."
)
@click.option("--json", "as_json", is_flag=True, help="Print as JSON.")
def mesh_info(
    mesh: str, materials: str | None, scale: float, default_material: str | None, as_json: bool
) -> None:
    """Load a mesh against a material table and report its facets.

    \b
    Example:
      rsolc mesh-info data/meshes/range_a_1p5u.obj -m data/materials.toml
    """
    from rsolc.model import load_satellite
    from rsolc.paths import DEFAULT_MATERIALS, data_path

    model = load_satellite(
        mesh,
        materials or data_path(DEFAULT_MATERIALS),
        scale=scale,
        default_material=default_material,
    )
    info: dict[str, Any] = {
        "mesh": mesh,
        "facets": model.n_facets,
        "dropped_faces": model.dropped_faces,
        "area_m2": model.area_by_material(),
        "total_area_m2": float(model.areas.sum()),
    }
    if as_json:
        click.echo(json.dumps(info, indent=2))
        return
    click.echo(
        f"{mesh}: {info['facets']} facets ({info['dropped_faces']} zero-area dropped), "
        f"{info['total_area_m2']:.6f} m^2"
    )
    for name, area in info["area_m2"].items():
        click.echo(f"  {name:<16}{area:.6f} m^2")


def _parse_bound(text: str) -> tuple[str, float, float]:
    from rsolc.errors import InputError
    from rsolc.materials import PARAMETER_NAMES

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
    return name, lo, hi


@cli.command("fit-brdf")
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
@click.option("--particles", default=1000, show_default=True, type=click.IntRange(2))
@click.option("--iterations", default=100, show_default=True, type=click.IntRange(1))
@click.option("--c1", default=0.5, show_default=True, help="PSO cognitive parameter.")
@click.option("--c2", default=0.3, show_default=True, help="PSO social parameter.")
@click.option("--w", default=0.9, show_default=True, help="PSO inertia weight.")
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
@click.option("--seed", default=0, show_default=True, type=click.IntRange(0))
@click.option(
    "--runs",
    default=1,
    show_default=True,
    type=click.IntRange(1),
    help="Independent swarms (paper Fig. 5); the best is kept.",
)
@click.option(
    "--runs-plot",
    type=click.Path(dir_okay=False),
    default=None,
    help="With --runs > 1: kernel densities of n and k (PNG/PDF).",
)
@click.option("--overwrite", is_flag=True, help="Replace an existing output.")
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar.")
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
    from rsolc.brdf_data import read_measurements
    from rsolc.brdf_fit import DEFAULT_BOUNDS, PAPER_BOUNDS, FitSettings, best_run, fit_runs
    from rsolc.fileio import atomic_output

    if output is not None and not overwrite and Path(output).exists():
        from rsolc.errors import InputError

        raise InputError("output exists; pass --overwrite to replace it", path=output)
    if runs_plot is not None and Path(runs_plot).suffix.lower() not in (".png", ".pdf"):
        from rsolc.errors import InputError

        raise InputError("plot output must end in .png or .pdf", path=runs_plot)
    bounds = PAPER_BOUNDS if bounds_name == "paper" else DEFAULT_BOUNDS
    for text in bound_overrides:
        name, lo, hi = _parse_bound(text)
        bounds = bounds.with_bound(name, lo, hi)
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
    if not quiet and not as_json:
        for note in meas.notes:
            click.echo(f"note: {note}", err=True)
        for why, count in meas.dropped.items():
            click.echo(f"dropped {count} rows: {why}", err=True)
    if runs > 1 and not quiet and not as_json:
        with click.progressbar(length=runs, label="fitting", file=sys.stderr) as bar:
            results = fit_runs(meas, settings, runs, seed=seed, on_run=lambda _: bar.update(1))
    else:
        results = fit_runs(meas, settings, runs, seed=seed)
    best = best_run(results)
    doc = best.to_json()
    doc["dropped_rows"] = meas.dropped
    if runs > 1:
        doc["runs"] = [{**r.to_json(), "settings": None} for r in results]
    if output is not None:
        with atomic_output(output) as tmp:
            tmp.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    if runs_plot is not None:
        from rsolc.plots import plot_fit_runs

        plot_fit_runs(results, runs_plot, title=f"{Path(measurements).name}: {runs} runs")
    if as_json:
        click.echo(json.dumps(doc, indent=2))
        return
    m = best.metrics["powell"]
    click.echo(
        f"Beard–Maxwell fit of {measurements}: {best.n_measurements} measurements, "
        f"{space} space, seed {seed}, run {best.run} of {runs}"
    )
    for name, value in zip(
        ("n", "k", "σ", "ψ", "Ω", "B", "ρ_D", "ρ_V"), best.material.to_array(), strict=True
    ):
        click.echo(f"  {name:<6}{value:>12.5g}")
    click.echo(f"  RMSE after PSO      {best.rmse_pso:>10.4g} sr^-1 (Eq. 8, linear)")
    click.echo(f"  RMSE after Powell   {best.rmse_powell:>10.4g} sr^-1")
    click.echo(f"  log-space RMSE      {m['rmse_log']:>10.4g}")
    click.echo(f"  median rel. error   {m['median_relative_error']:>10.4g}")
    if output is not None:
        click.echo(f"wrote {output}")
    if runs_plot is not None:
        click.echo(f"wrote {runs_plot}")


@cli.command()
@click.option(
    "-n",
    "--curves",
    "n_curves",
    default=7500,
    show_default=True,
    type=click.IntRange(1),
    help="Number of curves (classes drawn in turn: balanced).",
)
@click.option("--seed", default=0, show_default=True, type=click.IntRange(0))
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False), required=True, help="The dataset (HDF5)."
)
@click.option(
    "--duration",
    "duration_s",
    default=120.0,
    show_default=True,
    type=click.FloatRange(min=1.0),
    help="Curve length T_s in seconds.",
)
@click.option(
    "--rate",
    "rate_hz",
    default=10.0,
    show_default=True,
    type=click.FloatRange(min=0.1),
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
    type=click.FloatRange(0.0),
    help="Rotating maneuvers are redrawn until the body turns this far in the "
    "window, deg (0: the paper's ranges as printed).",
)
@click.option(
    "--tle",
    type=click.Path(dir_okay=False),
    default=None,
    help="TLE history (default: the shipped CryoSat-2 2010-2022).",
)
@click.option(
    "--site",
    type=click.Path(dir_okay=False),
    default=None,
    help="Site profile (default: Atlanta, GA).",
)
@click.option(
    "--telescope",
    type=click.Path(dir_okay=False),
    default=None,
    help="Telescope profile (default: the shipped 0.25 m).",
)
@click.option(
    "--mesh",
    type=click.Path(dir_okay=False),
    default=None,
    help="Satellite mesh (default: the 1.5U CubeSat).",
)
@click.option(
    "--materials",
    type=click.Path(dir_okay=False),
    default=None,
    help="Material table (default: Table 2).",
)
@click.option(
    "--min-elevation",
    "min_elevation_deg",
    default=30.0,
    show_default=True,
    type=click.FloatRange(0.0, 89.0),
    help="Lowest elevation of a pass, deg.",
)
@click.option(
    "--max-sun-altitude",
    "max_sun_altitude_deg",
    default=-12.0,
    show_default=True,
    type=click.FloatRange(-90.0, 0.0),
    help="The site is dark below this, deg.",
)
@click.option("--start", default=None, help="Only passes after this UTC time (ISO-8601).")
@click.option("--end", default=None, help="Only passes before this UTC time (ISO-8601).")
@click.option(
    "--workers",
    default=1,
    show_default=True,
    type=click.IntRange(1),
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
@click.option("--overwrite", is_flag=True, help="Replace an existing output.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar.")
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
    from rsolc.dataset import prepare_job, simulate_dataset
    from rsolc.errors import InputError
    from rsolc.simulate import ManeuverRanges, SimulationConfig

    if Path(output).exists() and not overwrite:
        raise InputError("output exists; pass --overwrite to replace it", path=output)
    cfg = SimulationConfig(
        n_curves=n_curves,
        seed=seed,
        duration_s=duration_s,
        rate_hz=rate_hz,
        ranges=ManeuverRanges(min_rotation_deg=min_rotation_deg),
        classes=tuple(c.strip() for c in classes.split(",") if c.strip()),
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


@cli.command("export-curve")
@click.argument("dataset", type=click.Path(dir_okay=False))
@click.option("--index", "-i", default=0, show_default=True, type=click.IntRange(0))
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False), required=True, help="The recording (.ecsv)."
)
@click.option("--overwrite", is_flag=True, help="Replace an existing output.")
def export_curve_cmd(dataset: str, index: int, output: str, overwrite: bool) -> None:
    """Write one simulated curve as an ECSV recording (docs/formats.md).

    \b
    Example:
      rsolc export-curve data.h5 --index 7 -o curve7.ecsv
    """
    from rsolc.dataset import export_curve

    out = export_curve(dataset, index, output, overwrite=overwrite)
    click.echo(f"wrote {out}")


@cli.command()
@click.argument("dataset", type=click.Path(dir_okay=False))
@click.option(
    "--arch",
    type=click.Choice(["paper", "rsolc"]),
    default="paper",
    show_default=True,
    help="paper: Sect. 6.3.1 exactly; rsolc: counts + gap mask + geometry channels.",
)
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False),
    required=True,
    help="The model file (.keras); .keras.json and .keras.npz go beside it.",
)
@click.option("--seed", default=0, show_default=True, type=click.IntRange(0))
@click.option(
    "--epochs",
    "max_epochs",
    default=400,
    show_default=True,
    type=click.IntRange(1),
    help="Most epochs (early stopping usually ends sooner).",
)
@click.option(
    "--patience",
    default=None,
    type=click.IntRange(1),
    help="Early-stopping patience on the validation loss, epochs  [default: paper 45, rsolc 20]",
)
@click.option("--batch-size", default=32, show_default=True, type=click.IntRange(1))
@click.option("--learning-rate", default=1e-3, show_default=True, type=click.FloatRange(min=0))
@click.option(
    "--dropout",
    default=0.6,
    show_default=True,
    type=click.FloatRange(0, 0.95),
    help="Dropout of the two dense layers (paper arch; the rsolc head uses 0.3).",
)
@click.option(
    "--activity-l2",
    default=1e-5,
    show_default=True,
    type=click.FloatRange(min=0),
    help="L2 activity regularisation of the convolutions (paper arch).",
)
@click.option(
    "--validation-fraction",
    default=0.1,
    show_default=True,
    type=click.FloatRange(0.01, 0.5),
    help="Share of the training split held out for early stopping.",
)
@click.option(
    "--time-reversal",
    default=None,
    type=click.FloatRange(0.0, 1.0),
    help="Share of training curves played backwards each epoch (accelerating and "
    "stabilizing swap)  [default: paper 0, rsolc 0.5]",
)
@click.option(
    "--fresh-noise/--stored-noise",
    default=None,
    help="Redraw each training curve's sensor noise every epoch from its stored "
    "expected signal  [default: paper stored, rsolc fresh]",
)
@click.option(
    "--lr-patience",
    default=None,
    type=click.IntRange(0),
    help="Halve the learning rate after this many epochs without a better "
    "validation loss (0: constant)  [default: paper 0, rsolc 6]",
)
@click.option("--overwrite", is_flag=True, help="Replace an existing model.")
@click.option("--quiet", "-q", is_flag=True, help="No per-epoch progress.")
def train(
    dataset: str,
    arch: str,
    output: str,
    seed: int,
    max_epochs: int,
    patience: int | None,
    batch_size: int,
    learning_rate: float,
    dropout: float,
    activity_l2: float,
    validation_fraction: float,
    time_reversal: float | None,
    fresh_noise: bool | None,
    lr_patience: int | None,
    overwrite: bool,
    quiet: bool,
) -> None:
    """Train a classifier on a dataset's training split (Keras, CPU).

    \b
    Example:
      rsolc train data.h5 --arch paper -o models/paper.keras --seed 1
      rsolc train data.h5 --arch rsolc -o models/rsolc.keras --seed 1
    """
    import dataclasses

    from rsolc.models import default_hyper
    from rsolc.training import export_model
    from rsolc.training import train as run_train

    base = default_hyper(arch)
    hyper = dataclasses.replace(
        base,
        learning_rate=learning_rate,
        batch_size=batch_size,
        max_epochs=max_epochs,
        patience=base.patience if patience is None else patience,
        dropout=dropout,
        activity_l2=activity_l2,
        validation_fraction=validation_fraction,
        time_reversal=base.time_reversal if time_reversal is None else time_reversal,
        fresh_noise=base.fresh_noise if fresh_noise is None else fresh_noise,
        lr_patience=base.lr_patience if lr_patience is None else lr_patience,
    )

    def report(epoch: int, logs: dict[str, float]) -> None:
        if not quiet:
            click.echo(
                f"epoch {epoch:4d}  loss {logs.get('loss', float('nan')):.4f}  "
                f"acc {logs.get('accuracy', float('nan')):.4f}  "
                f"val_loss {logs.get('val_loss', float('nan')):.4f}  "
                f"val_acc {logs.get('val_accuracy', float('nan')):.4f}",
                err=True,
            )

    result = run_train(
        dataset, output, arch=arch, hyper=hyper, seed=seed, on_epoch=report, overwrite=overwrite
    )
    export_model(output)
    click.echo(
        f"wrote {output} ({result.epochs} epochs, best {result.best_epoch}, "
        f"{result.seconds_per_epoch:.1f} s/epoch, best val_loss {result.best_val_loss:.4f})"
    )


@cli.command("export-model")
@click.argument("model", type=click.Path(dir_okay=False))
def export_model_cmd(model: str) -> None:
    """Write a model's weights for the C++ forward pass (MODEL.keras.npz).

    \b
    Example:
      rsolc export-model models/paper.keras
    """
    from rsolc.training import export_model

    click.echo(f"wrote {export_model(model)}")


@cli.command()
@click.argument("model", type=click.Path(dir_okay=False))
@click.argument("dataset", type=click.Path(dir_okay=False))
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write the results as JSON here (and a PNG beside it).",
)
@click.option(
    "--gap-fraction",
    default=0.2,
    show_default=True,
    type=click.FloatRange(0, 0.9),
    help="Share of samples removed in random gaps for the robustness score.",
)
@click.option("--seed", default=0, show_default=True, type=click.IntRange(0))
@click.option(
    "--splits",
    default=0,
    show_default=True,
    type=click.IntRange(0),
    help="Also retrain on N random stratified splits and report mean +- std.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the results as JSON.")
def evaluate(
    model: str,
    dataset: str,
    output: str | None,
    gap_fraction: float,
    seed: int,
    splits: int,
    as_json: bool,
) -> None:
    """Score a model on a dataset's test split (paper Figs. 12 and 13).

    With --splits N the model's architecture is also retrained, with its
    settings, on N random stratified splits (slow: N trainings), and the
    mean and standard deviation of their accuracies are reported.

    \b
    Example:
      rsolc evaluate models/paper.keras data.h5 -o eval.json
    """
    from rsolc.evaluation import evaluate as run_eval
    from rsolc.evaluation import plot_evaluation
    from rsolc.fileio import atomic_output

    result = run_eval(model, dataset, gap_fraction=gap_fraction, seed=seed)
    if splits:
        from rsolc.evaluation import evaluate_splits

        with click.progressbar(length=splits, label="retraining", file=sys.stderr) as bar:
            result["resplits"] = evaluate_splits(
                model, dataset, splits, seed=seed, on_split=lambda k, r: bar.update(1)
            )
    if output is not None:
        with atomic_output(output) as tmp:
            tmp.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
        plot_evaluation(result, Path(output).with_suffix(".png"))
    if as_json:
        click.echo(json.dumps(result, indent=2))
        return
    click.echo(
        f"{result['arch']} on {result['curves']} test curves: accuracy "
        f"{100 * result['accuracy']:.1f} % ({100 * result['with_gaps']['accuracy']:.1f} % "
        f"with {100 * gap_fraction:.0f} % of samples in gaps)"
    )
    names = result["class_order"]
    click.echo(
        "confusion (rows: true, columns: predicted): " + " ".join(f"{n[:5]:>6}" for n in names)
    )
    for n, row in zip(names, result["confusion"], strict=True):
        click.echo(f"  {n:<13}" + " ".join(f"{v:6.2f}" for v in row))
    snr = result["inactive_by_peak_snr"]
    click.echo(
        "inactive by peak SNR: "
        + ", ".join(f"{k} {100 * v['accuracy']:.0f} %" for k, v in snr.items() if v["curves"])
    )
    if splits:
        rs = result["resplits"]
        click.echo(
            f"{splits} random splits: accuracy {100 * rs['accuracy_mean']:.1f} "
            f"+- {100 * rs['accuracy_std']:.1f} %"
        )
    if output is not None:
        click.echo(f"wrote {output} and {Path(output).with_suffix('.png')}")


@cli.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option(
    "--model",
    "-m",
    type=click.Path(dir_okay=False),
    default=None,
    help="A model trained by rsolc train (default: the shipped one).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the results as JSON.")
def classify(files: tuple[str, ...], model: str | None, as_json: bool) -> None:
    """Classify recorded light curves: accelerating, inactive, stabilizing, tumbling.

    FILES are plain CSVs (columns time, ISO-8601 UTC or seconds, and counts)
    or ECSV recordings written by rsolc (which carry the geometry the
    rsolc network also uses).

    \b
    Example:
      rsolc classify curve.ecsv other.csv --json
    """
    import numpy as np

    from rsolc.classifier import load_classifier
    from rsolc.paths import DEFAULT_MODEL, FALLBACK_MODEL, model_path
    from rsolc.recording import read_recording

    # Without --model: the rsolc network where a recording carries the geometry
    # it uses (ECSV), the paper's network for counts alone (plain CSV).
    chosen = (
        [load_classifier(model)]
        if model
        else [
            load_classifier(model_path(DEFAULT_MODEL)),
            load_classifier(model_path(FALLBACK_MODEL)),
        ]
    )
    rows: list[dict[str, Any]] = []
    for f in files:
        rec = read_recording(f, min_samples=min(c.preprocessing.min_samples for c in chosen))
        clf = next(
            (c for c in chosen if all(src in rec.series for src in c.required_columns())),
            chosen[-1],
        )
        p = clf.probabilities(clf.prepare_recording(rec))[0]
        rows.append(
            {
                "file": f,
                "class": clf.class_names[int(np.argmax(p))],
                "probabilities": {n: float(v) for n, v in zip(clf.class_names, p, strict=True)},
                "model": str(clf.path),
            }
        )
    if as_json:
        click.echo(json.dumps(rows, indent=2))
        return
    names = chosen[0].class_names
    click.echo(f"{'file':<40} {'class':<13}" + "".join(f"{n[:12]:>13}" for n in names) + "  model")
    for r in rows:
        click.echo(
            f"{r['file']:<40} {r['class']:<13}"
            + "".join(f"{r['probabilities'][n]:>13.3f}" for n in names)
            + f"  {Path(r['model']).name}"
        )


@cli.group()
def plot() -> None:
    """Draw figures (PNG or PDF by the output's suffix).

    \b
    Example:
      rsolc plot brdf aluminum.json --theta-i 10 --theta-i 50 -o brdf.png
    """


@plot.command("brdf")
@click.argument("material", type=click.Path(dir_okay=False))
@click.option(
    "--theta-i",
    "theta_i",
    type=float,
    multiple=True,
    required=True,
    help="Incidence zenith angle in degrees (repeatable).",
)
@click.option(
    "--data",
    type=click.Path(dir_okay=False),
    default=None,
    help="Measurements to overlay (standard CSV or LUMOS).",
)
@click.option("--drop-bad", is_flag=True, help="Drop bad rows of --data instead of failing.")
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False), default="brdf.png", show_default=True
)
def plot_brdf_cmd(
    material: str, theta_i: tuple[float, ...], data: str | None, drop_bad: bool, output: str
) -> None:
    """Render a fitted material's BRDF over viewing directions (paper Fig. 6).

    MATERIAL is a JSON written by fit-brdf (or any JSON with the eight keys).

    \b
    Example:
      rsolc plot brdf aluminum.json --theta-i 10 --theta-i 50 \\
          --data data/brdf/synthetic_aluminum.csv -o aluminum.png
    """
    from rsolc.brdf_data import read_measurements
    from rsolc.materials import read_material_json
    from rsolc.plots import plot_brdf

    mat = read_material_json(material)
    meas = read_measurements(data, drop_bad=drop_bad) if data else None
    out = plot_brdf(mat, theta_i, output, data=meas, title=Path(material).name)
    click.echo(f"wrote {out}")


@plot.command("curve")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option(
    "--index",
    "-i",
    default=0,
    show_default=True,
    type=click.IntRange(0),
    help="Curve index in a dataset (ignored for a recording).",
)
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False), default="curve.png", show_default=True
)
def plot_curve_cmd(file: str, index: int, output: str) -> None:
    """Draw one curve as the paper's Figs. 7-10 (dataset HDF5 or ECSV recording).

    \b
    Example:
      rsolc plot curve data.h5 --index 3 -o curve3.png
      rsolc plot curve recording.ecsv -o rec.pdf
    """
    from rsolc.plots import plot_curve
    from rsolc.recording import load_curve

    out = plot_curve(load_curve(file, index), output)
    click.echo(f"wrote {out}")


@plot.command("dataset")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False), default="dataset.png", show_default=True
)
def plot_dataset_cmd(file: str, output: str) -> None:
    """Class balance, peak-SNR histogram and the pass-geometry maps of Fig. 4.

    \b
    Example:
      rsolc plot dataset data.h5 -o data.png
    """
    from rsolc.dataset import read_dataset
    from rsolc.plots import plot_dataset

    out = plot_dataset(read_dataset(file), output)
    click.echo(f"wrote {out}")


def main(argv: list[str] | None = None) -> None:
    """Run the CLI; user errors become one line on stderr and exit 2."""
    from rsolc.errors import InputError

    try:
        cli.main(args=argv, prog_name="rsolc", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("rsolc: aborted", err=True)
        sys.exit(130)
    except click.UsageError as exc:
        # One line, like every other error; the hint names the command's help.
        cmd = exc.ctx.command_path if exc.ctx is not None else "rsolc"
        click.echo(f"rsolc: error: {exc.format_message()} (see '{cmd} --help')", err=True)
        sys.exit(2)
    except click.ClickException as exc:
        click.echo(f"rsolc: error: {exc.format_message()}", err=True)
        sys.exit(exc.exit_code)
    except InputError as exc:
        click.echo(f"rsolc: error: {exc}", err=True)
        sys.exit(2)
    except KeyboardInterrupt:
        click.echo("rsolc: interrupted", err=True)
        sys.exit(130)


if __name__ == "__main__":
    main()
