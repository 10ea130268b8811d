"""Running a trained classifier: loading it, preparing curves, predicting.

A model is a ``.keras`` file with two files beside it: ``.keras.json``
(the preprocessing, class names and settings; without it the file is not
an rsolc model) and ``.keras.npz`` (the exported weights). Prediction runs
the C++ forward pass from the exported weights, so TensorFlow is needed
only to train; the ``.keras`` file itself is only ever opened in Keras safe
mode. A model trained with time reversal predicts each curve twice, forward
and backwards (accelerating and stabilizing swapped), and averages the two
(docs/physics.md §11).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rsolc import paths
from rsolc.errors import InputError
from rsolc.ml.preprocess import Preprocessing, prepare, resample

if TYPE_CHECKING:
    from rsolc.dataset.recording import Recording

F64 = NDArray[np.float64]


def sidecar_path(model_path: str | Path) -> Path:
    """The JSON that travels with a model file."""
    p = Path(model_path)
    return p.with_name(p.name + ".json")


def exported_path(model_path: str | Path) -> Path:
    """The exported weights (C++ forward pass) of a model file."""
    p = Path(model_path)
    return p.with_name(p.name + ".npz")


def mirrored_labels(names: tuple[str, ...]) -> NDArray[np.int64]:
    """The class of each class's curves played backwards: accelerating and
    stabilizing swap (ERRATA: one is the other reversed in time), inactive and
    tumbling stay; -1 where the mirror class is not in the dataset."""
    swap = {"accelerating": "stabilizing", "stabilizing": "accelerating"}
    return np.array(
        [names.index(swap.get(n, n)) if swap.get(n, n) in names else -1 for n in names],
        dtype=np.int64,
    )


@dataclass
class Classifier:
    """A trained model ready to predict."""

    path: Path
    meta: dict[str, Any]
    preprocessing: Preprocessing
    class_names: tuple[str, ...]
    _net: Any

    @property
    def time_symmetric(self) -> bool:
        """Whether predictions average the curve and its time reversal: the
        model was trained on reversed curves and every class has its mirror."""
        reversal = float(self.meta.get("hyper", {}).get("time_reversal", 0.0))
        return reversal > 0.0 and bool(np.all(mirrored_labels(self.class_names) >= 0))

    def forward(self, x: NDArray[np.floating[Any]], threads: int = 0) -> F64:
        """The network's own output (N, K) for prepared inputs (N, length, C)."""
        return np.asarray(
            self._net.predict(np.ascontiguousarray(x, dtype=np.float64), threads=threads)
        )

    def probabilities(self, x: NDArray[np.floating[Any]], threads: int = 0) -> F64:
        """Class probabilities (N, K) for prepared inputs (N, length, C).

        For a time-symmetric model, the mean of the network on the curve and,
        with accelerating and stabilizing swapped, on the curve played
        backwards (all channels reversed, as in training)."""
        p = self.forward(x, threads)
        if self.time_symmetric:
            back = self.forward(np.asarray(x)[:, ::-1, :], threads)
            p = 0.5 * (p + back[:, mirrored_labels(self.class_names)])
        return p

    def required_columns(self) -> tuple[str, ...]:
        """Per-sample columns a recording must have besides time and counts."""
        from rsolc.ml.preprocess import _SOURCES

        return tuple(_SOURCES[c] for c in self.preprocessing.ancillary)

    def prepare_recording(self, rec: Any) -> NDArray[np.float32]:
        """One recording (rsolc.dataset.recording.Recording) as a (1, length, C) input."""
        pre = self.preprocessing
        time_s = np.asarray(rec.time_s, dtype=np.float64)
        span = time_s[-1] - time_s[0]
        needed = (pre.length - 1) / pre.rate_hz
        if span < needed - 0.5 / pre.rate_hz:
            raise InputError(
                f"the recording spans {span:.1f} s; the model needs "
                f"{needed:.1f} s at {pre.rate_hz:g} Hz ({pre.length} samples)",
                path=rec.source,
            )
        counts = resample(time_s, np.asarray(rec.counts, dtype=np.float64), pre)[None, :]
        series = {}
        for name in pre.ancillary:
            from rsolc.ml.preprocess import _SOURCES

            src = _SOURCES[name]
            if src not in rec.series:
                raise InputError(
                    f"the model ({self.meta.get('arch')}) needs the column "
                    f"{src!r}; a plain CSV has only time and counts: use an ECSV "
                    "recording or a model without ancillary channels",
                    path=rec.source,
                )
            series[src] = resample(time_s, np.asarray(rec.series[src], dtype=np.float64), pre)[
                None, :
            ]
        try:
            return prepare(counts, pre, series)
        except InputError as exc:
            raise InputError(exc.message, path=rec.source) from None


def load_classifier(model_path: str | Path) -> Classifier:
    """Load a model for prediction (no TensorFlow; nothing in the file is executed)."""
    from rsolc.ml.export import ExportedModel, load_exported

    p = Path(model_path)
    if not p.is_file():
        raise InputError("model file not found", path=p)
    side = sidecar_path(p)
    try:
        meta = json.loads(side.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        raise InputError(
            f"not an rsolc model: {side.name} is missing or unreadable", path=p
        ) from None
    if not isinstance(meta, dict) or meta.get("format") != "rsolc-model":
        raise InputError(f"not an rsolc model: {side.name} has no rsolc-model format", path=p)
    weights = exported_path(p)
    if not weights.is_file():
        raise InputError(
            f"the exported weights {weights.name} are missing; run 'rsolc export-model {p}'", path=p
        )
    try:
        pre = Preprocessing.from_dict(meta["preprocessing"])
        names = tuple(str(c) for c in meta["class_names"])
    except (KeyError, TypeError) as exc:
        raise InputError(f"not an rsolc model: bad sidecar ({exc})", path=p) from None
    return Classifier(p, meta, pre, names, ExportedModel(load_exported(weights)))


def candidate_classifiers(model: str | Path | None = None) -> tuple[Classifier, ...]:
    """The classifiers a recording is classified with, in order of preference.

    Parameters
    ----------
    model : str or Path, optional
        A model trained by ``rsolc train``. Without it, the shipped models.

    Returns
    -------
    tuple of Classifier
        ``model`` alone if given; else the shipped rsolc network
        (:data:`rsolc.paths.DEFAULT_MODEL`, which needs the geometry columns of
        an ECSV recording) and then the paper's network
        (:data:`rsolc.paths.FALLBACK_MODEL`, counts alone).

    Raises
    ------
    InputError
        A model file is missing or is not an rsolc model.
    """
    if model:
        return (load_classifier(model),)
    return (
        load_classifier(paths.model_path(paths.DEFAULT_MODEL)),
        load_classifier(paths.model_path(paths.FALLBACK_MODEL)),
    )


def select_classifier(recording: Recording, candidates: Sequence[Classifier]) -> Classifier:
    """The classifier for one recording: the first that finds its columns there.

    Parameters
    ----------
    recording : Recording
        The recording to classify (:func:`rsolc.dataset.recording.read_recording`).
    candidates : sequence of Classifier
        In order of preference, e.g. from :func:`candidate_classifiers`; not empty.

    Returns
    -------
    Classifier
        The first candidate whose :meth:`Classifier.required_columns` are all
        in ``recording.series``; the last candidate if none is (its
        :meth:`Classifier.prepare_recording` then says which column is missing).
    """
    if not candidates:
        raise ValueError("select_classifier needs at least one candidate")
    return next(
        (c for c in candidates if all(src in recording.series for src in c.required_columns())),
        candidates[-1],
    )
