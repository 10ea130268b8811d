"""Classifiers: ``rsolc train`` and ``rsolc export-model``."""

from __future__ import annotations

from pathlib import Path

import click

from rsolc_cli.options import count, number, overwrite_option, quiet_option, seed_option
from rsolc_cli.outputs import check_outputs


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
    check_outputs(*model_files(output), inputs=(dataset,), overwrite=overwrite)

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
    # The weights are derived from MODEL (and its .json) and always replaced.
    check_outputs(model_files(model)[2], inputs=model_files(model)[:2], overwrite=True)
    from rsolc.ml.training import export_model

    click.echo(f"wrote {export_model(model)}")


def model_files(model: str) -> tuple[Path, ...]:
    """A model file and the two that travel with it (.keras.json, .keras.npz)."""
    p = Path(model)
    return (p, p.with_name(p.name + ".json"), p.with_name(p.name + ".npz"))
