"""Classifying recordings: ``rsolc classify``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from rsolc_cli.options import json_option, overwrite_option, track_options
from rsolc_cli.outputs import JsonCommand, check_outputs, emit_json, shipped_models, to_stdout
from rsolc_cli.train import model_files


@click.command(cls=JsonCommand)
# No check here (exists, dir_okay, readable): click would end the whole batch
# on one bad argument; the reader refuses each bad file on its own line.
@click.argument("files", nargs=-1, required=True, type=click.Path(readable=False))
@click.option(
    "--model",
    "-m",
    type=click.Path(dir_okay=False),
    default=None,
    help="A model trained by rsolc train (default: the shipped ones, chosen by the "
    "columns each file has).",
)
@track_options
@json_option("the results", legacy_flag=True)
@overwrite_option(help="Replace an existing --json file.")
def classify(
    files: tuple[str, ...],
    model: str | None,
    track: str | None,
    channel: int | None,
    json_out: str | None,
    overwrite: bool,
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

    Each file is judged alone: one that cannot be read (missing, a
    directory, a FIFO, unreadable, too large, or refused by the checks) is
    reported on its own line (in the JSON as {"file", "error"}, and not on
    stderr with --json -) and the others are still classified; the exit
    status is then 2.

    \b
    Example:
      rsolc classify curve.ecsv other.csv --json -
      rsolc classify curve.ecsv other.csv --json results.json
      rsolc classify data/real/mmt_cara_tracks.csv --track 18905819
    """
    check_outputs(
        json_out,
        inputs=(*files, *(model_files(model) if model is not None else shipped_models())),
        overwrite=overwrite,
    )
    from rsolc.ml.classifier import candidate_classifiers
    from rsolc.recordings import TrackError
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
        if not to_stdout(json_out):
            click.echo(line, err=True)

    for f in files:
        for got in _classify_file(f, chosen, track, channel):
            if isinstance(got, BaseException):
                failure(f, got)
            else:
                rows.append(got)
    if not to_stdout(json_out):
        _print_classified(rows, chosen[0].class_names)
    emit_json(rows, json_out)
    if failed:
        raise SystemExit(EXIT_INPUT)


def _classify_file(
    f: str, chosen: Any, track: str | None, channel: int | None
) -> list[dict[str, Any] | BaseException]:
    """classify's result, or the error, for each recording (track) of one file."""
    from rsolc.errors import InputError
    from rsolc.ml.classifier import select_classifier
    from rsolc.recordings import TrackError, read_tracks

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
    if rec.meta.get("duplicate_rows"):
        row["duplicate_rows"] = int(rec.meta["duplicate_rows"])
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
        if r.get("duplicate_rows"):
            n = r["duplicate_rows"]
            click.echo(
                f"{'':<{width}}   note: {n} repeated row{'s' if n > 1 else ''} dropped "
                "(one camera, one epoch, the same magnitude)"
            )
