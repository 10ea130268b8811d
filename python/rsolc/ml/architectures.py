"""The classifiers: the paper's CNN and rsolc's network (Keras).

``paper``: exactly Sect. 6.3.1 — three Conv1D layers of 6, 24 and 24
filters with kernels 5, 10 and 10, each followed by ReLU, batch
normalisation and max-pooling by 4, with activity regularisation on the
convolutions; two dense layers of 120 with ReLU and dropout 0.6; softmax
over the four classes. The paper gives neither the regulariser's strength
nor the learning rate: L2 activity regularisation 1e-5 and Adam at 1e-3
(docs/physics.md §11).

``rsolc``: a deeper residual-free CNN over the counts, a gap mask and the
geometry channels every real recording with a known TLE and site has
(elevation, range, phase angle, SNR) — the paper's conclusion proposes
exactly these. Six blocks of a same-padded, dilated convolution with
batch normalisation, ReLU and max-pooling by 2 (the last block's receptive
field, about 150 s, spans the whole window, so a feature can compare how
fast the curve varies early with how fast it varies late), then global
average pooling and a small dense head.

``counts``: the ``rsolc`` network on the counts and the gap mask alone, for
what an observer has — a plain time series, no TLE or site. It is trained
also on curves cut to random windows of 20 s and more (the rest masked), so
that short real tracks look like something it has seen (docs/physics.md §11).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

ARCHITECTURES = ("paper", "rsolc", "counts")


@dataclass(frozen=True)
class Hyper:
    """Hyperparameters; defaults are the paper's (or documented choices)."""

    learning_rate: float = 1e-3
    batch_size: int = 32
    max_epochs: int = 400
    patience: int = 45
    dropout: float = 0.6
    activity_l2: float = 1e-5
    validation_fraction: float = 0.1  # of the training split, for early stopping
    # Augmentations (docs/physics.md §11); the paper uses neither.
    time_reversal: float = 0.0  # share of training curves reversed in time each epoch
    fresh_noise: bool = False  # redraw the sensor noise of every training curve each epoch
    # Learning-rate schedule: halve the rate after this many epochs without a
    # better validation loss (0: constant rate, as the paper).
    lr_patience: int = 0
    lr_factor: float = 0.5
    # Share of training curves cut to a random window of at least
    # rsolc.ml.preprocess.MIN_WINDOW_S (moved to the start, the rest masked).
    crop_fraction: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return asdict(self)


def build_model(arch: str, length: int, channels: int, n_classes: int, hyper: Hyper) -> Any:
    """A compiled Keras model of the named architecture."""
    import keras

    if arch == "paper":
        model = _paper(keras, length, channels, n_classes, hyper)
    elif arch in ("rsolc", "counts"):
        model = _rsolc(keras, length, channels, n_classes, hyper)
    else:
        from rsolc.errors import InputError

        raise InputError(f"unknown --arch {arch!r}; expected one of {', '.join(ARCHITECTURES)}")
    model.compile(
        optimizer=keras.optimizers.Adam(learning_rate=hyper.learning_rate),
        loss="categorical_crossentropy",
        metrics=["accuracy"],
    )
    return model


def _paper(keras: Any, length: int, channels: int, n_classes: int, h: Hyper) -> Any:
    layers = keras.layers
    reg = keras.regularizers.L2(h.activity_l2)
    stack: list[Any] = [keras.Input(shape=(length, channels))]
    for filters, kernel in ((6, 5), (24, 10), (24, 10)):
        stack += [
            layers.Conv1D(filters, kernel, activity_regularizer=reg),
            layers.Activation("relu"),
            layers.BatchNormalization(),
            layers.MaxPooling1D(4),
        ]
    stack += [
        layers.Flatten(),
        layers.Dense(120, activation="relu"),
        layers.Dropout(h.dropout),
        layers.Dense(120, activation="relu"),
        layers.Dropout(h.dropout),
        layers.Dense(n_classes, activation="softmax"),
    ]
    return keras.Sequential(stack, name="paper_cnn")


def _rsolc(keras: Any, length: int, channels: int, n_classes: int, h: Hyper) -> Any:
    layers = keras.layers
    stack: list[Any] = [keras.Input(shape=(length, channels))]
    # (filters, dilation) per block; each block halves the length, so the
    # last block sees the whole 120 s of the 10 Hz curve.
    blocks: Sequence[tuple[int, int]] = (
        (24, 1),
        (48, 2),
        (64, 2),
        (96, 4),
        (96, 4),
        (128, 4),
    )
    for filters, dilation in blocks:
        stack += [
            layers.Conv1D(filters, 7, padding="same", dilation_rate=dilation, use_bias=False),
            layers.BatchNormalization(),
            layers.Activation("relu"),
            layers.MaxPooling1D(2),
        ]
    stack += [
        layers.GlobalAveragePooling1D(),
        layers.Dense(64, activation="relu"),
        layers.Dropout(0.3),
        layers.Dense(n_classes, activation="softmax"),
    ]
    return keras.Sequential(stack, name="rsolc_net")


#: Hyperparameters whose default depends on the architecture (the paper's
#: network keeps the paper's training exactly).
ARCH_DEFAULTS: dict[str, dict[str, Any]] = {
    "paper": {"time_reversal": 0.0, "fresh_noise": False, "lr_patience": 0, "patience": 45},
    "rsolc": {"time_reversal": 0.5, "fresh_noise": True, "lr_patience": 6, "patience": 20},
    "counts": {
        "time_reversal": 0.5,
        "fresh_noise": True,
        "lr_patience": 6,
        "patience": 20,
        "crop_fraction": 0.3,
    },
}


def default_hyper(arch: str) -> Hyper:
    """The hyperparameters ``rsolc train --arch ARCH`` uses by default."""
    return Hyper(**ARCH_DEFAULTS.get(arch, {}))


#: Input channels of each architecture (rsolc.ml.preprocess.CHANNELS).
ARCH_CHANNELS = {
    "paper": ("counts",),
    "rsolc": ("counts", "mask", "elevation", "log_range", "phase_angle", "log_snr"),
    "counts": ("counts", "mask"),
}
