"""Training and evaluating the classifiers on a simulated dataset.

``train`` fits a network on the dataset's stored training split, holding out
a stratified validation share of it for early stopping (the test split is
never seen while training), and writes the Keras model, its sidecar (the
preprocessing, the class names, the settings and the history) and the
exported weights the C++ forward pass runs from. ``evaluate`` scores a model
on the stored test split as the paper's Figs. 12 and 13 do.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar, cast

import numpy as np
from numpy.typing import NDArray

from rsolc._version import __version__
from rsolc.dataset.store import Dataset
from rsolc.errors import InputError
from rsolc.fileio import atomic_output, check_new_output, sha256_file
from rsolc.ml.architectures import ARCH_CHANNELS, Hyper, build_model, default_hyper
from rsolc.ml.classifier import exported_path, mirrored_labels, sidecar_path
from rsolc.ml.preprocess import (
    MIN_WINDOW_S,
    Preprocessing,
    cut_windows,
    prepare,
    random_crops,
    random_gaps,
)
from rsolc.pipeline import redraw_noise
from rsolc.rng import generator


def _quiet_tensorflow() -> None:
    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")


def _onehot(labels: NDArray[Any], k: int) -> NDArray[np.float32]:
    out = np.zeros((labels.size, k), dtype=np.float32)
    out[np.arange(labels.size), labels.astype(np.int64)] = 1.0
    return out


def _telescope_of(data: Dataset) -> Any:
    """The telescope profile stored in a dataset (for redrawing its noise)."""
    import tempfile

    from rsolc.radiometry.profiles import load_telescope

    text = json.loads(data.attrs["profiles"])["telescope"]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp, "telescope.toml")
        path.write_text(text, encoding="utf-8")
        return load_telescope(path)


def split_validation(
    labels: NDArray[Any], train_idx: NDArray[np.int64], fraction: float, seed: int
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Stratified (fit, validation) indices out of the training split."""
    rng = generator(seed, 0, "validation")
    val: list[int] = []
    for c in np.unique(labels[train_idx]):
        members = train_idx[labels[train_idx] == c]
        k = round(fraction * members.size)
        val += rng.permutation(members)[:k].tolist()
    val_idx = np.sort(np.array(val, dtype=np.int64))
    fit_idx = np.setdiff1d(train_idx, val_idx)
    return fit_idx, val_idx


@dataclass
class TrainResult:
    """What ``train`` did."""

    model_path: Path
    epochs: int
    best_epoch: int
    seconds: float
    seconds_per_epoch: float
    best_val_loss: float
    history: dict[str, list[float]]


class _TrainingBatches:
    """Training batches, each epoch with fresh random gaps on half of the
    curves and, where the hyperparameters ask, fresh sensor noise and curves
    reversed in time.

    Keras is imported only inside :func:`train`, so this class has no Keras
    base; :func:`_with_keras_base` puts ``keras.utils.PyDataset`` under it.
    Every random number comes from ``rng``, per batch in a fixed order: the
    noise seed (fresh noise), the gapped curves, the cropped curves, the gaps,
    the reversed curves, the crop windows; at the end of each epoch the new order of the curves.
    """

    def __init__(
        self,
        *,
        data: Dataset,
        counts: NDArray[np.float64],
        labels: NDArray[np.int64],
        fit_idx: NDArray[np.int64],
        pre: Preprocessing,
        hp: Hyper,
        mirror: NDArray[Any],
        n_classes: int,
        telescope: Any,
        rng: np.random.Generator,
    ) -> None:
        super().__init__()
        self.data = data
        self.counts = counts
        self.labels = labels
        self.fit_idx = fit_idx
        self.pre = pre
        self.hp = hp
        self.mirror = mirror
        self.n_classes = n_classes
        self.telescope = telescope  # used only with hp.fresh_noise
        self.rng = rng
        self.order = fit_idx.copy()

    def __len__(self) -> int:
        return int(np.ceil(self.order.size / self.hp.batch_size))

    def _batch_counts(self, idx: NDArray[np.int64]) -> NDArray[np.float64]:
        """The counts of the curves ``idx``: stored, or with freshly drawn noise."""
        if not self.hp.fresh_noise:
            return self.counts[idx]
        # The stored expected signal and variance through the engine's
        # noise and digitisation again, under a new key (§6).
        fresh = redraw_noise(
            self.data.series("electrons")[idx].astype(np.float64),
            self.data.series("variance")[idx].astype(np.float64),
            self.telescope,
            seed=int(self.rng.integers(2**62)),
            threads=1,
        )
        return fresh.astype(np.float64)

    def __getitem__(self, i: int) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        bs = self.hp.batch_size
        idx = np.sort(self.order[i * bs : (i + 1) * bs])
        c = self._batch_counts(idx)
        gapped = self.rng.uniform(size=idx.size) < 0.5
        # A cropped curve gets no random gaps (they would empty a short window).
        cut = np.zeros(idx.size, dtype=bool)
        if self.hp.crop_fraction > 0.0:  # no draw otherwise: older models retrain alike
            cut = self.rng.uniform(size=idx.size) < self.hp.crop_fraction
        gapped &= ~cut
        if gapped.any():
            c = c.copy()
            c[gapped] = random_gaps(c[gapped], self.rng, self.pre.gap_fraction_train)
        series = self.pre.dataset_series(self.data, idx)
        y = self.labels[idx].copy()
        if self.hp.time_reversal > 0.0:
            rev = (self.rng.uniform(size=idx.size) < self.hp.time_reversal) & (self.mirror[y] >= 0)
            c = c.copy()
            c[rev] = c[rev, ::-1]
            for v in series.values():
                v[rev] = v[rev, ::-1]
            y[rev] = self.mirror[y[rev]]
        if cut.any():
            c = c.copy()
            sub = {k: v[cut] for k, v in series.items()}
            part = c[cut]
            random_crops(part, self.rng, self.pre.rate_hz, sub, min_observed=self.pre.min_samples)
            c[cut] = part
            for k, v in sub.items():
                series[k][cut] = v
        return prepare(c, self.pre, series), _onehot(y, self.n_classes)

    def on_epoch_end(self) -> None:
        self.order = self.rng.permutation(self.fit_idx)


class _EpochReport:
    """Calls ``on_epoch`` (if any) after every epoch with (epoch, logs), epochs from 1.

    Put on ``keras.callbacks.Callback`` by :func:`_with_keras_base`.
    """

    def __init__(self, on_epoch: Callable[[int, dict[str, float]], None] | None) -> None:
        super().__init__()
        self.report_to = on_epoch

    def on_epoch_end(self, epoch: int, logs: dict[str, float] | None = None) -> None:
        if self.report_to is not None:
            self.report_to(epoch + 1, dict(logs or {}))


_T = TypeVar("_T")


def _with_keras_base(cls: type[_T], base: type) -> type[_T]:
    """``cls`` with the Keras class ``base`` under it (``cls`` first in the MRO)."""
    namespace = {"__module__": cls.__module__, "__doc__": cls.__doc__}
    return cast("type[_T]", type(cls.__name__, (cls, base), namespace))


def _callbacks(
    keras: Any, hp: Hyper, on_epoch: Callable[[int, dict[str, float]], None] | None
) -> list[Any]:
    """Early stopping on the validation loss, the epoch report and, with
    ``hp.lr_patience``, the learning-rate schedule (first)."""
    stop = keras.callbacks.EarlyStopping(
        monitor="val_loss", patience=hp.patience, restore_best_weights=True
    )
    report = _with_keras_base(_EpochReport, keras.callbacks.Callback)(on_epoch)
    callbacks = [stop, report]
    if hp.lr_patience > 0:
        callbacks.insert(
            0,
            keras.callbacks.ReduceLROnPlateau(
                monitor="val_loss",
                factor=hp.lr_factor,
                patience=hp.lr_patience,
                min_lr=hp.learning_rate / 64,
            ),
        )
    return callbacks


def _check_train_args(out: Path, overwrite: bool, arch: str) -> None:
    if out.suffix != ".keras":
        raise InputError("the model file must end in .keras", path=out)
    check_new_output(out, overwrite)
    if arch not in ARCH_CHANNELS:
        raise InputError(f"unknown --arch {arch!r}; expected one of {', '.join(ARCH_CHANNELS)}")


def _fresh_noise_telescope(data: Dataset, dataset: str | Path) -> Any:
    """The telescope to redraw the noise with; the stored series it needs are checked."""
    # Checked before TensorFlow is imported, so the error is one clean line.
    if not (data.has_series("electrons") and data.has_series("variance")):
        raise InputError(
            "fresh noise needs the dataset's series/electrons and series/variance",
            path=dataset,
        )
    return _telescope_of(data)


def _check_enough_curves(
    train_idx: NDArray[np.int64],
    fit_idx: NDArray[np.int64],
    val_idx: NDArray[np.int64],
    fraction: float,
    dataset: str | Path,
) -> None:
    """Early stopping needs curves to fit and curves to validate on (checked
    before TensorFlow is imported)."""
    if fit_idx.size == 0 or val_idx.size == 0:
        raise InputError(
            f"too few curves to train: the training split holds {train_idx.size}, of which "
            f"{val_idx.size} for validation ({fraction:.0%} of each class, rounded) and "
            f"{fit_idx.size} to fit; both need at least one (simulate more curves)",
            path=dataset,
        )


def train(
    dataset: str | Path,
    output: str | Path,
    *,
    arch: str = "paper",
    hyper: Hyper | None = None,
    seed: int = 0,
    on_epoch: Callable[[int, dict[str, float]], None] | None = None,
    overwrite: bool = False,
    split: NDArray[Any] | None = None,
) -> TrainResult:
    """Train a classifier on a dataset's training split and save it.

    Parameters
    ----------
    dataset : path
        An HDF5 dataset written by ``rsolc simulate``.
    output : path
        The model file (``.keras``); ``.keras.json`` and ``.keras.npz``
        are written beside it.
    arch : {"paper", "rsolc", "counts"}
    hyper : Hyper, optional
        Default: the architecture's (``rsolc.ml.architectures.default_hyper``).
    seed : int
        Keras, the gap augmentation and the validation split are keyed by it.
    on_epoch : callable, optional
        Called after every epoch with (epoch, logs).
    split : array, optional
        A train (0) / test (1) split to use instead of the stored one
        (``evaluate --splits``).
    """
    _quiet_tensorflow()
    out = Path(output)
    _check_train_args(out, overwrite, arch)
    from rsolc.dataset.store import read_dataset

    hp = default_hyper(arch) if hyper is None else hyper
    data = read_dataset(dataset)
    names = data.class_names
    counts = data.counts.astype(np.float64)
    labels = data.labels.astype(np.int64)
    split = data.split if split is None else np.asarray(split)
    cfg = data.config
    if cfg is None:
        raise InputError("the dataset has no config attribute", path=dataset)
    pre = Preprocessing(length=counts.shape[1], rate_hz=cfg.rate_hz, channels=ARCH_CHANNELS[arch])
    train_idx = np.flatnonzero(split == 0)
    fit_idx, val_idx = split_validation(labels, train_idx, hp.validation_fraction, seed)
    _check_enough_curves(train_idx, fit_idx, val_idx, hp.validation_fraction, dataset)
    mirror = mirrored_labels(names)
    telescope = _fresh_noise_telescope(data, dataset) if hp.fresh_noise else None
    import keras

    keras.utils.set_random_seed(seed)
    model = build_model(arch, pre.length, len(pre.channels), len(names), hp)
    rng = generator(seed, 0, "gaps")
    x_val = prepare(counts[val_idx], pre, pre.dataset_series(data, val_idx))
    y_val = _onehot(labels[val_idx], len(names))
    callbacks = _callbacks(keras, hp, on_epoch)
    batches = _with_keras_base(_TrainingBatches, keras.utils.PyDataset)(
        data=data,
        counts=counts,
        labels=labels,
        fit_idx=fit_idx,
        pre=pre,
        hp=hp,
        mirror=mirror,
        n_classes=len(names),
        telescope=telescope,
        rng=rng,
    )
    t0 = time.perf_counter()
    history = model.fit(
        batches,
        validation_data=(x_val, y_val),
        epochs=hp.max_epochs,
        callbacks=callbacks,
        verbose=0,
        shuffle=False,
    )
    seconds = time.perf_counter() - t0
    hist = {k: [float(v) for v in vals] for k, vals in history.history.items()}
    epochs = len(hist.get("loss", []))
    best_epoch = int(np.argmin(hist["val_loss"])) + 1 if epochs else 0
    _save(
        model,
        out,
        {
            "format": "rsolc-model",
            "format_version": 1,
            "rsolc_version": __version__,
            "arch": arch,
            "class_names": list(names),
            "preprocessing": pre.as_dict(),
            "hyper": hp.as_dict(),
            "seed": seed,
            "dataset": str(dataset),
            "dataset_sha256": sha256_file(Path(dataset)),
            "dataset_config": json.loads(cfg.to_json()),
            "epochs": epochs,
            "best_epoch": best_epoch,
            "train_seconds": seconds,
            "history": hist,
        },
    )
    return TrainResult(
        out,
        epochs,
        best_epoch,
        seconds,
        seconds / max(1, epochs),
        float(min(hist["val_loss"])) if epochs else float("nan"),
        hist,
    )


#: Training curves the out-of-distribution reference is computed from (at most).
REFERENCE_CURVES = 3000


def attach_reference(model_path: str | Path, dataset: str | Path, *, seed: int = 0) -> Path:
    """Store in a model's sidecar the training curves' feature ranges and top
    probabilities that :mod:`rsolc.ml.ood` compares recordings with.

    Computed on up to REFERENCE_CURVES curves of the dataset's training split
    (drawn with ``seed``) as the model saw them in training (a model trained
    on crops: that share cut to 20–120 s windows), through the exported
    network (so the model must be exported).
    """
    from rsolc.dataset.store import read_dataset
    from rsolc.ml.classifier import load_classifier
    from rsolc.ml.ood import reference_statistics

    clf = load_classifier(model_path)
    data = read_dataset(dataset)
    train_idx = np.flatnonzero(np.asarray(data.split) == 0)
    rng = np.random.default_rng(seed)
    idx = np.sort(rng.choice(train_idx, min(REFERENCE_CURVES, train_idx.size), replace=False))
    counts = np.asarray(data.counts[idx], dtype=np.float64)
    pre = clf.preprocessing
    series = pre.dataset_series(data, idx)
    mag = np.asarray(data.series("magnitude")[idx], dtype=np.float64)
    mag = np.where(np.isfinite(mag), mag, np.nan)
    lengths = np.full(idx.size, counts.shape[1])
    crop = float(clf.meta.get("hyper", {}).get("crop_fraction", 0.0))
    if crop > 0.0:
        # As the model saw them in training: that share cut to 20–120 s windows.
        shortest = min(counts.shape[1], round(MIN_WINDOW_S * pre.rate_hz))
        for i in np.flatnonzero(rng.uniform(size=idx.size) < crop):
            keep = int(rng.integers(shortest, counts.shape[1] + 1))
            start = np.array([int(rng.integers(0, counts.shape[1] - keep + 1))])
            if np.isfinite(counts[i, start[0] : start[0] + keep]).sum() < pre.min_samples:
                continue
            for a in (counts, mag, *series.values()):
                a[i] = cut_windows(a[i : i + 1], start, keep)[0]
            lengths[i] = keep
    p = clf.probabilities(prepare(counts, pre, series), lengths=lengths)
    ref = reference_statistics(counts, mag, p.max(axis=1))
    ref["dataset"] = Path(dataset).name
    side = sidecar_path(model_path)
    meta = json.loads(side.read_text(encoding="utf-8"))
    meta["reference"] = ref
    with atomic_output(side, overwrite=True) as tmp:
        tmp.write_text(json.dumps(meta, indent=2), encoding="utf-8")
    return side


def _save(model: Any, out: Path, meta: dict[str, Any]) -> None:
    with atomic_output(out, overwrite=True) as tmp:
        # Keras insists on a .keras name; that second temporary goes too if saving fails.
        keras_tmp = tmp.with_suffix(".keras")
        try:
            model.save(keras_tmp)
            os.replace(keras_tmp, tmp)
        finally:
            keras_tmp.unlink(missing_ok=True)
    with atomic_output(sidecar_path(out), overwrite=True) as tmp:
        tmp.write_text(json.dumps(meta, indent=2), encoding="utf-8")


def load_keras(model_path: str | Path) -> Any:
    """A trained model, loaded in Keras safe mode (no code in the file runs)."""
    import zipfile

    p = Path(model_path)
    if not p.is_file():
        raise InputError("model file not found", path=p)
    # Checked before TensorFlow is imported, so a wrong file costs no start-up.
    if p.suffix != ".keras" or not zipfile.is_zipfile(p):
        raise InputError("not an rsolc model (not a .keras archive)", path=p)
    _quiet_tensorflow()
    import keras

    try:
        return keras.saving.load_model(p, safe_mode=True, compile=False)
    except Exception as exc:
        raise InputError(
            f"not an rsolc model ({type(exc).__name__}: {exc})".splitlines()[0], path=p
        ) from None


def export_model(model_path: str | Path) -> Path:
    """Write the weights the C++ forward pass runs from, beside the model."""
    from rsolc.ml.export import export_keras, save_exported

    target = exported_path(model_path)
    with atomic_output(target, overwrite=True) as tmp:
        save_exported(export_keras(load_keras(model_path)), tmp)
    return target


__all__ = ["TrainResult", "attach_reference", "exported_path", "sidecar_path", "train"]
