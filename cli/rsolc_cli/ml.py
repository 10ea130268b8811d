"""Classifiers: ``rsolc train``, ``evaluate``, ``classify``, ``export-model``."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import click

from rsolc_cli.options import (
    count,
    json_option,
    number,
    overwrite_option,
    quiet_option,
    seed_option,
    track_options,
)


@click.command()
@click.argument("dataset", type=click.Path(dir_okay=False))
@click.option(
    "--arch",
    type=click.Choice(["paper", "rsolc", "counts"]),
    default="paper",
    show_default=True,
    help="paper: Sect. 6.3.1 exactly; rsolc: counts + gap mask + geometry channels; "
    "counts: the rsolc network on counts + gap mask alone (plain recordings).",
)
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False),
    required=True,
    help="The model file (.keras); .keras.json and .keras.npz go beside it.",
)
@seed_option()
@click.option(
    "--epochs",
    "max_epochs",
    default=400,
    show_default=True,
    type=count(1),
    help="Most epochs (early stopping usually ends sooner).",
)
@click.option(
    "--patience",
    default=None,
    type=count(1),
    help="Early-stopping patience on the validation loss, epochs  [default: paper 45, rsolc 20]",
)
@click.option("--batch-size", default=32, show_default=True, type=count(1, 65536))
@click.option("--learning-rate", default=1e-3, show_default=True, type=number(0, 10, min_open=True))
@click.option(
    "--dropout",
    default=0.6,
    show_default=True,
    type=number(0, 0.95),
    help="Dropout of the two dense layers (paper arch; the rsolc head uses 0.3).",
)
@click.option(
    "--activity-l2",
    default=1e-5,
    show_default=True,
    type=number(0, 1),
    help="L2 activity regularisation of the convolutions (paper arch).",
)
@click.option(
    "--validation-fraction",
    default=0.1,
    show_default=True,
    type=number(0.01, 0.5),
    help="Share of the training split held out for early stopping.",
)
@click.option(
    "--time-reversal",
    default=None,
    type=number(0.0, 1.0),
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
    type=count(0),
    help="Halve the learning rate after this many epochs without a better "
    "validation loss (0: constant)  [default: paper 0, rsolc 6]",
)
@click.option(
    "--crop-fraction",
    default=None,
    type=number(0.0, 1.0),
    help="Share of training curves cut to a random window of 20 s or more, the rest "
    "masked, so short recordings look familiar  [default: counts 0.3, others 0]",
)
@overwrite_option(help="Replace an existing model.")
@quiet_option(help="No per-epoch progress.")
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
    crop_fraction: float | None,
    overwrite: bool,
    quiet: bool,
) -> None:
    """Train a classifier on a dataset's training split (Keras, CPU).

    \b
    Example:
      rsolc train data.h5 --arch paper -o models/paper.keras --seed 1
      rsolc train data.h5 --arch rsolc -o models/rsolc.keras --seed 1
      rsolc train data.h5 --arch counts -o models/counts.keras --seed 1
    """
    from rsolc.fileio import check_output

    for path in _model_files(output):
        check_output(path, overwrite=overwrite, inputs=(dataset,))

    import dataclasses

    from rsolc.ml.architectures import default_hyper
    from rsolc.ml.training import attach_reference, export_model
    from rsolc.ml.training import train as run_train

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
        crop_fraction=base.crop_fraction if crop_fraction is None else crop_fraction,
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
    attach_reference(output, dataset, seed=seed)
    click.echo(
        f"wrote {output} ({result.epochs} epochs, best {result.best_epoch}, "
        f"{result.seconds_per_epoch:.1f} s/epoch, best val_loss {result.best_val_loss:.4f})"
    )


@click.command("export-model")
@click.argument("model", type=click.Path(dir_okay=False))
def export_model_cmd(model: str) -> None:
    """Write a model's weights for the C++ forward pass (MODEL.keras.npz).

    \b
    Example:
      rsolc export-model models/paper.keras
    """
    from rsolc.fileio import check_output

    # The weights are derived from MODEL and always replaced; checked first.
    check_output(_model_files(model)[2], overwrite=True, inputs=(model,))
    from rsolc.ml.training import export_model

    click.echo(f"wrote {export_model(model)}")


@click.command()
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
    type=number(0, 0.9),
    help="Share of samples removed in random gaps for the robustness score.",
)
@seed_option()
@overwrite_option(help="Replace existing results.")
@click.option(
    "--splits",
    default=0,
    show_default=True,
    type=count(0, 1000),
    help="Also retrain on N random stratified splits and report mean +- std.",
)
@json_option()
def evaluate(
    model: str,
    dataset: str,
    output: str | None,
    gap_fraction: float,
    seed: int,
    overwrite: bool,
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
    if output is not None:
        _check_evaluation_outputs(model, dataset, output, overwrite)
    from rsolc.fileio import atomic_output
    from rsolc.ml.evaluation import evaluate as run_eval
    from rsolc.ml.evaluation import plot_evaluation

    result = run_eval(model, dataset, gap_fraction=gap_fraction, seed=seed)
    if splits:
        from rsolc.ml.evaluation import evaluate_splits

        with click.progressbar(length=splits, label="retraining", file=sys.stderr) as bar:
            result["resplits"] = evaluate_splits(
                model, dataset, splits, seed=seed, on_split=lambda k, r: bar.update(1)
            )
    if output is not None:
        with atomic_output(output, overwrite=overwrite) as tmp:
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
    click.echo(
        "shorter windows: "
        + ", ".join(
            f"{k} s {100 * v['accuracy']:.1f} %"
            for k, v in result["by_length"].items()
            if v["accuracy"] is not None
        )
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


def _model_files(model: str) -> tuple[Path, ...]:
    """A model file and the two that travel with it (.keras.json, .keras.npz)."""
    p = Path(model)
    return (p, p.with_name(p.name + ".json"), p.with_name(p.name + ".npz"))


def _check_evaluation_outputs(model: str, dataset: str, output: str, overwrite: bool) -> None:
    """The JSON and the PNG beside it: new (or --overwrite), distinct, none of the inputs."""
    from rsolc.fileio import check_distinct_outputs, check_output

    figure = Path(output).with_suffix(".png")
    check_distinct_outputs(output, figure)
    for path in (output, figure):
        check_output(path, overwrite=overwrite, inputs=(*_model_files(model), dataset))


@click.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option(
    "--model",
    "-m",
    type=click.Path(dir_okay=False),
    default=None,
    help="A model trained by rsolc train (default: the shipped ones, chosen by the "
    "columns each file has).",
)
@track_options
@json_option()
def classify(
    files: tuple[str, ...], model: str | None, track: str | None, channel: int | None, as_json: bool
) -> None:
    """Classify recorded light curves: accelerating, inactive, stabilizing, tumbling.

    FILES are plain CSVs (columns time, ISO-8601 UTC or seconds, and counts
    or mag), ECSV recordings written by rsolc (which carry the geometry the
    rsolc network also uses) or Mini-MegaTORTORA track files (the native
    download or NASA CARA's CSV; one result per track). Curves of 20 s to
    10 minutes at any cadence are resampled to the model's; longer than the
    model's 120 s window they are classified in overlapping windows and the
    probabilities averaged. A recording unlike the training curves is
    classified but flagged, with the reason.

    A file that cannot be read is reported on its own line (in --json as
    {"file", "error"}) and the others are still classified; the exit status
    is then 2.

    \b
    Example:
      rsolc classify curve.ecsv other.csv --json
      rsolc classify data/real/mmt_cara_tracks.csv --track 18905819
    """
    from rsolc.ml.classifier import candidate_classifiers
    from rsolc.recordings.recording import TrackError
    from rsolc_cli.main import EXIT_INPUT, describe_error

    chosen = candidate_classifiers(model)
    rows: list[dict[str, Any]] = []
    failed = 0

    def failure(f: str, exc: BaseException) -> None:
        nonlocal failed
        status, line = describe_error(exc)
        if status != EXIT_INPUT:
            raise exc  # a bug is not a bad file
        failed += 1
        row: dict[str, Any] = {"file": f, "error": line.removeprefix("rsolc: error: ")}
        if isinstance(exc, TrackError):
            row["track"] = exc.track
        rows.append(row)
        if not as_json:
            click.echo(line, err=True)

    for f in files:
        for got in _classify_file(f, chosen, track, channel):
            if isinstance(got, BaseException):
                failure(f, got)
            else:
                rows.append(got)
    if as_json:
        click.echo(json.dumps(rows, indent=2))
    else:
        _print_classified(rows, chosen[0].class_names)
    if failed:
        raise SystemExit(EXIT_INPUT)


def _classify_file(
    f: str, chosen: Any, track: str | None, channel: int | None
) -> list[dict[str, Any] | BaseException]:
    """classify's result, or the error, for each recording (track) of one file."""
    from rsolc.errors import InputError
    from rsolc.ml.classifier import select_classifier
    from rsolc.recordings.recording import TrackError, read_tracks

    try:
        # The model's own minimum is checked on its grid, after resampling.
        recs = read_tracks(f, min_samples=2, track=track, channel=channel)
    except Exception as exc:
        return [exc]
    out: list[dict[str, Any] | BaseException] = []
    for rec in recs:
        if isinstance(rec, BaseException):
            out.append(rec)
            continue
        track_id = rec.meta.get("track")
        try:
            out.append(_classified(f, rec, select_classifier(rec, chosen)))
        except InputError as exc:
            out.append(exc if track_id is None else TrackError.of(exc, str(track_id)))
        except Exception as exc:
            out.append(exc)
    return out


def _classified(f: str, rec: Any, clf: Any) -> dict[str, Any]:
    """classify's result for one recording: class, probabilities, flags."""
    from rsolc.ml.ood import flags
    from rsolc.ml.preprocess import MIN_WINDOW_S

    result = clf.classify(rec)
    pre = clf.preprocessing
    trained_on_crops = float(clf.meta.get("hyper", {}).get("crop_fraction", 0.0)) > 0.0
    shortest = MIN_WINDOW_S if trained_on_crops else (pre.length - 1) / pre.rate_hz
    found = flags(
        rec, result, clf.meta.get("reference"), rate_hz=pre.rate_hz, shortest_trained_s=shortest
    )
    row: dict[str, Any] = {"file": f}
    if rec.meta.get("track") is not None:
        row["track"] = str(rec.meta["track"])
    row.update(result)
    row["unlike_training"] = bool(found)
    row["flags"] = found
    return row


def _print_classified(rows: list[dict[str, Any]], names: tuple[str, ...]) -> None:
    good = [r for r in rows if "error" not in r]
    if not good:
        return
    label = {id(r): r["file"] + (f"#{r['track']}" if "track" in r else "") for r in good}
    width = max(40, *(len(v) + 1 for v in label.values()))
    click.echo(
        f"{'file':<{width}} {'class':<13}" + "".join(f"{n[:12]:>13}" for n in names) + "  model"
    )
    for r in good:
        click.echo(
            f"{label[id(r)]:<{width}} {r['class']:<13}"
            + "".join(f"{r['probabilities'].get(n, float('nan')):>13.3f}" for n in names)
            + f"  {Path(r['model']).name}"
        )
        for fl in r["flags"]:
            click.echo(f"{'':<{width}}   ! unlike the training data: {fl['flag']}: {fl['reason']}")
