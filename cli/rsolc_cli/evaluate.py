"""Scoring a classifier: ``rsolc evaluate``."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import click

from rsolc_cli.options import count, json_option, number, overwrite_option, seed_option
from rsolc_cli.outputs import JsonCommand, check_outputs, emit_json, to_stdout
from rsolc_cli.train import model_files


@click.command(cls=JsonCommand)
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
@json_option("the results", legacy_flag=True)
def evaluate(
    model: str,
    dataset: str,
    output: str | None,
    gap_fraction: float,
    seed: int,
    overwrite: bool,
    splits: int,
    json_out: str | None,
) -> None:
    """Score a model on a dataset's test split (paper Figs. 12 and 13).

    With --splits N the model's architecture is also retrained, with its
    settings, on N random stratified splits (slow: N trainings), and the
    mean and standard deviation of their accuracies are reported.

    \b
    Example:
      rsolc evaluate models/paper.keras data.h5 -o eval.json
      rsolc evaluate models/paper.keras data.h5 --json - | jq .accuracy
    """
    figure = None if output is None else Path(output).with_suffix(".png")
    check_outputs(
        output, figure, json_out, inputs=(*model_files(model), dataset), overwrite=overwrite
    )
    from rsolc.ml.evaluation import evaluate as run_eval
    from rsolc.ml.evaluation import plot_evaluation

    result = run_eval(model, dataset, gap_fraction=gap_fraction, seed=seed)
    if splits:
        from rsolc.ml.evaluation import evaluate_splits

        with click.progressbar(length=splits, label="retraining", file=sys.stderr) as bar:
            result["resplits"] = evaluate_splits(
                model, dataset, splits, seed=seed, on_split=lambda k, r: bar.update(1)
            )
    if output is not None and figure is not None:
        from rsolc.reports import write_json

        write_json(result, output)
        plot_evaluation(result, figure)
    if to_stdout(json_out):
        emit_json(result, json_out)
        return
    _print_evaluation(result, gap_fraction, splits)
    if output is not None:
        click.echo(f"wrote {output} and {figure}")
    emit_json(result, json_out)


def _print_evaluation(result: dict[str, Any], gap_fraction: float, splits: int) -> None:
    """The scores, readable."""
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
