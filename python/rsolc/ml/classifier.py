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

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rsolc import paths
from rsolc.errors import InputError
from rsolc.ml.preprocess import MIN_WINDOW_S, Preprocessing, prepare, resample
from rsolc.reading import load_json

if TYPE_CHECKING:
    from rsolc.recordings.model import Recording

F64 = NDArray[np.float64]

#: Bounds on a model sidecar's values (docs/formats.md, "Limits on input files").
MAX_CLASSES = 64
MAX_LENGTH = 1_000_000
MAX_RATE_HZ = 1e4
#: A recording whose median sample interval is longer than this, seconds, is
#: refused: a 30 deg/s rotation would be under-sampled and the model would see
#: only an interpolation of a few points (finer sampling than the model's is
#: resampled; coarser is flagged as unlike the training data).
MAX_STEP_S = 2.0
#: Longest recording classified, seconds (cut into overlapping windows).
MAX_SPAN_S = 600.0

_PREPROCESSING_KEYS = ("length", "rate_hz", "channels", "gap_fraction_train", "min_samples")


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

    def probabilities(
        self,
        x: NDArray[np.floating[Any]],
        threads: int = 0,
        lengths: NDArray[np.integer[Any]] | None = None,
    ) -> F64:
        """Class probabilities (N, K) for prepared inputs (N, length, C).

        For a time-symmetric model, the mean of the network on the curve and,
        with accelerating and stabilizing swapped, on the curve played
        backwards (all channels reversed, as in training). ``lengths``: the
        samples of each input that hold the recording (a short one sits at the
        start, the rest masked); only those are reversed, so the reversed curve
        also starts at the start, as every training curve does. An output that
        is not finite is an InputError, never a class."""
        p = self.forward(x, threads)
        if self.time_symmetric:
            back = np.asarray(x)[:, ::-1, :].copy()
            if lengths is not None:
                # The tail past the recording holds its last value (as the gap
                # filling of prepare leaves it), the mask channel stays 0.
                mask = (
                    self.preprocessing.channels.index("mask")
                    if ("mask" in self.preprocessing.channels)
                    else None
                )
                for i, k in enumerate(lengths):
                    if 0 < k < x.shape[1]:
                        back[i, :k] = x[i, k - 1 :: -1]
                        back[i, k:] = back[i, k - 1]
                        if mask is not None:
                            back[i, k:, mask] = x[i, k:, mask]
            back_p = self.forward(back, threads)
            p = 0.5 * (p + back_p[:, mirrored_labels(self.class_names)])
        if not np.all(np.isfinite(p)):
            raise InputError(f"the network {self.path.name} gave outputs that are not finite")
        return p

    def required_columns(self) -> tuple[str, ...]:
        """Per-sample columns a recording must have besides time and counts."""
        from rsolc.ml.preprocess import _SOURCES

        return tuple(_SOURCES[c] for c in self.preprocessing.ancillary)

    def prepare_recording(self, rec: Any) -> NDArray[np.float32]:
        """One recording (rsolc.recordings.Recording) as inputs (W, length, C):
        one window of the model's length if the recording is that long or
        shorter, else overlapping windows (:meth:`prepare_windows`)."""
        return self.prepare_windows(rec).x

    def prepare_windows(self, rec: Any) -> Windows:
        """A recording of MIN_WINDOW_S to MAX_SPAN_S as the model's inputs.

        Resampled onto the model's grid (linear interpolation; grid points far
        from any observed sample are gaps, masked). A recording shorter than
        the model's window sits at the start of one input, the rest a gap, as
        the counts network saw in training; a longer one is cut into windows
        of the model's length starting every half length, and one more ending
        at the recording's end if the last would leave more than one grid step
        out (docs/formats.md, "classify").
        """
        pre = self.preprocessing
        time_s = np.asarray(rec.time_s, dtype=np.float64)
        raw_counts = np.asarray(rec.counts, dtype=np.float64)
        _check_information(time_s, raw_counts, pre, rec.source)
        span = float(time_s[-1] - time_s[0])
        half_step = 0.5 / pre.rate_hz
        if span < MIN_WINDOW_S - half_step:
            raise InputError(
                f"the recording spans {span:.1f} s; classify needs at least {MIN_WINDOW_S:g} s",
                path=rec.source,
            )
        if span > MAX_SPAN_S + half_step:
            raise InputError(
                f"the recording spans {span:.1f} s; classify takes at most {MAX_SPAN_S:g} s "
                "(10 minutes): cut it into shorter recordings",
                path=rec.source,
            )
        window = (pre.length - 1) / pre.rate_hz
        step = 1.0 / pre.rate_hz
        # Windows every half model length; at most the last grid step is left out.
        starts = np.arange(0.0, max(span - window - step, 0.0) + 1e-9, pre.length // 2 * step)
        if starts[-1] + window < span - step - 1e-9:
            starts = np.append(starts, span - window)
        sources = {}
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
            sources[src] = np.asarray(rec.series[src], dtype=np.float64)
        t = time_s - time_s[0]
        inputs, lengths, kept = [], [], []
        problem: InputError | None = None
        for start in starts:
            try:
                counts = resample(t, raw_counts, pre, start=start)[None, :]
                series = {}
                for k, v in sources.items():
                    try:
                        series[k] = resample(t, v, pre, start=start)[None, :]
                    except InputError as exc:
                        raise InputError(f"column {k!r}: {exc.message}") from None
                inputs.append(prepare(counts, pre, series))
            except InputError as exc:
                at = f"the window at {start:.0f} s: " if len(starts) > 1 else ""
                problem = InputError(at + exc.message, path=rec.source)
                continue
            grid = start + np.arange(pre.length) / pre.rate_hz
            lengths.append(int(np.sum(grid <= t[-1] + half_step)))
            kept.append(float(start))
        if not inputs:
            assert problem is not None
            raise problem
        x = np.concatenate(inputs)
        if not np.all(np.isfinite(x)):
            raise InputError("the prepared curve is not finite", path=rec.source)
        return Windows(x, np.array(lengths, dtype=np.int64), np.array(kept), span, len(starts))

    def classify(self, rec: Any, threads: int = 0) -> dict[str, Any]:
        """Class and probabilities of one recording (the mean over its windows).

        Returns
        -------
        dict
            ``class``, ``probabilities`` (name to probability), ``windows``
            (their start times, s, and each one's class), ``span_s``, ``model``.
        """
        w = self.prepare_windows(rec)
        per = self.probabilities(w.x, threads, lengths=w.lengths)
        p = per.mean(axis=0)
        return {
            "class": self.class_names[int(np.argmax(p))],
            "probabilities": {n: float(v) for n, v in zip(self.class_names, p, strict=True)},
            "span_s": w.span_s,
            "windows": [
                {"start_s": float(s), "class": self.class_names[int(np.argmax(q))]}
                for s, q in zip(w.starts_s, per, strict=True)
            ],
            "windows_dropped": w.n_cut - len(w.starts_s),
            "model": str(self.path),
        }


@dataclass(frozen=True)
class Windows:
    """A recording prepared for a model: inputs, how much of each is recording."""

    x: NDArray[np.float32]  # (W, length, C)
    lengths: NDArray[np.int64]  # grid samples of each window inside the recording
    starts_s: F64  # each window's start, s from the first sample
    span_s: float
    n_cut: int  # windows cut, including any dropped for too few observed samples


def _check_information(time_s: F64, counts: F64, pre: Preprocessing, source: Any) -> None:
    """Refuse a recording that carries no information for the model: counts
    not finite or constant, or sampled so coarsely that no light curve is left."""
    if time_s.size > 1:
        step = float(np.median(np.diff(time_s)))
        if step > MAX_STEP_S:
            raise InputError(
                f"the recording is sampled every {step:.4g} s (median); classify needs "
                f"a sample at least every {MAX_STEP_S:g} s (the model was trained at "
                f"{pre.rate_hz:g} Hz)",
                path=source,
            )
    c = counts
    if np.any(np.isinf(c)):
        raise InputError("counts are not finite", path=source)
    seen = c[np.isfinite(c)]
    if seen.size and float(np.max(seen)) == float(np.min(seen)):
        raise InputError(
            f"the counts are constant ({seen[0]:g}): there is no light curve to classify",
            path=source,
        )


def load_classifier(model_path: str | Path) -> Classifier:
    """Load a model for prediction (no TensorFlow; nothing in the file is executed).

    The sidecar is checked (:func:`read_sidecar`) and so is its agreement
    with the network: the input length and channels, and one class name
    per output.
    """
    from rsolc.ml.export import ExportedModel, load_exported

    p = Path(model_path)
    if not p.is_file():
        raise InputError("model file not found", path=p)
    meta = read_sidecar(p)
    weights = exported_path(p)
    if not weights.exists():
        raise InputError(
            f"the exported weights {weights.name} are missing; run 'rsolc export-model {p}'", path=p
        )
    pre = _preprocessing(meta["preprocessing"], p)
    names = _class_names(meta["class_names"], p)
    net = ExportedModel(load_exported(weights))
    _check_agreement(net, pre, names, p)
    return Classifier(p, meta, pre, names, net)


def read_sidecar(model_path: str | Path) -> dict[str, Any]:
    """A model's sidecar JSON (``MODEL.json``), read and checked.

    Raises
    ------
    InputError
        Missing or unreadable (within the JSON limits of :mod:`rsolc.reading`),
        not an ``rsolc-model``, or a value of the wrong type or out of range:
        class names, preprocessing, hyper-parameters.
    """
    p = Path(model_path)
    side = sidecar_path(p)
    if not side.exists():
        raise InputError(f"not an rsolc model: {side.name} is missing or unreadable", path=p)
    try:
        meta = load_json(side, what="model sidecar")
    except InputError as exc:
        where = f" (line {exc.line})" if exc.line is not None else ""
        raise InputError(f"not an rsolc model: {side.name}{where}: {exc.message}", path=p) from None
    if not isinstance(meta, dict) or meta.get("format") != "rsolc-model":
        raise InputError(f"not an rsolc model: {side.name} has no rsolc-model format", path=p)
    version = meta.get("format_version", 1)
    if type(version) is not int or version > 1:
        raise _bad(side, "format_version", f"must be 1 (this rsolc reads 1), got {version!r}")
    for key in ("preprocessing", "class_names"):
        if key not in meta:
            raise _bad(side, key, "is missing")
    _preprocessing(meta["preprocessing"], p)
    _class_names(meta["class_names"], p)
    _check_hyper(meta.get("hyper", {}), side)
    if not isinstance(meta.get("arch", ""), str):
        raise _bad(side, "arch", f"must be a string, got {meta['arch']!r}")
    return meta


def _bad(side: Path, key: str, what: str) -> InputError:
    return InputError(f"not an rsolc model: bad sidecar: {what}", path=side, key=key)


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return (
        isinstance(value, (int, float))
        and not isinstance(value, bool)
        and math.isfinite(float(value))
    )


def _class_names(value: Any, model: Path) -> tuple[str, ...]:
    side = sidecar_path(model)
    if not isinstance(value, list) or not 2 <= len(value) <= MAX_CLASSES:
        raise _bad(side, "class_names", f"must be a list of 2 to {MAX_CLASSES} names")
    for name in value:
        if not isinstance(name, str) or not name.strip() or len(name) > 100:
            raise _bad(side, "class_names", f"must be non-empty strings, got {name!r}")
        if not name.isprintable():
            # A name is printed in the classify table: no line breaks or escapes.
            raise _bad(side, "class_names", f"must be printable text, got {name!r}")
    if len(set(value)) != len(value):
        raise _bad(side, "class_names", f"must be distinct, got {value}")
    return tuple(value)


def _preprocessing(value: Any, model: Path) -> Preprocessing:
    """The sidecar's preprocessing, every value checked before it is used."""
    side = sidecar_path(model)
    if not isinstance(value, dict):
        raise _bad(side, "preprocessing", "must be an object")
    extra = sorted(set(value) - set(_PREPROCESSING_KEYS))
    if extra:
        raise _bad(side, "preprocessing", f"unknown keys {extra}")
    default = Preprocessing()
    length = value.get("length", default.length)
    if not _is_int(length) or not 2 <= length <= MAX_LENGTH:
        raise _bad(side, "preprocessing.length", f"must be an integer in [2, {MAX_LENGTH}]")
    rate = value.get("rate_hz", default.rate_hz)
    if not _is_number(rate) or not 0.0 < float(rate) <= MAX_RATE_HZ:
        raise _bad(side, "preprocessing.rate_hz", f"must be a number in (0, {MAX_RATE_HZ:g}] Hz")
    min_samples = value.get("min_samples", default.min_samples)
    if not _is_int(min_samples) or not 2 <= min_samples <= length:
        raise _bad(side, "preprocessing.min_samples", "must be an integer in [2, length]")
    gaps = value.get("gap_fraction_train", default.gap_fraction_train)
    if not _is_number(gaps) or not 0.0 <= float(gaps) < 1.0:
        raise _bad(side, "preprocessing.gap_fraction_train", "must be a number in [0, 1)")
    channels = value.get("channels", list(default.channels))
    if not isinstance(channels, list) or not all(isinstance(c, str) for c in channels):
        raise _bad(side, "preprocessing.channels", "must be a list of channel names")
    try:
        return Preprocessing(length, float(rate), tuple(channels), float(gaps), min_samples)
    except InputError as exc:
        raise _bad(side, "preprocessing.channels", exc.message) from None


def _check_hyper(value: Any, side: Path) -> None:
    """The hyper-parameters: names of :class:`~rsolc.ml.architectures.Hyper`,
    finite numbers or booleans; time_reversal in [0, 1]."""
    from dataclasses import fields

    from rsolc.ml.architectures import Hyper

    if not isinstance(value, dict):
        raise _bad(side, "hyper", "must be an object")
    known = {f.name for f in fields(Hyper)}
    for key, item in value.items():
        if key not in known:
            raise _bad(side, f"hyper.{key}", f"unknown; expected one of {', '.join(sorted(known))}")
        if not (isinstance(item, bool) or _is_number(item)):
            raise _bad(side, f"hyper.{key}", f"must be a finite number, got {item!r}")
    reversal = value.get("time_reversal", 0.0)
    if isinstance(reversal, bool) or not 0.0 <= float(reversal) <= 1.0:
        raise _bad(side, "hyper.time_reversal", f"must be in [0, 1], got {reversal!r}")


def _check_agreement(net: Any, pre: Preprocessing, names: tuple[str, ...], model: Path) -> None:
    """The sidecar and the network describe the same model."""
    side = sidecar_path(model)
    time, channels = net.input_shape
    if time is not None and time != pre.length:
        raise _bad(side, "preprocessing.length", f"is {pre.length}; the network takes {time}")
    if channels is not None and channels != len(pre.channels):
        raise _bad(
            side,
            "preprocessing.channels",
            f"names {len(pre.channels)} channels; the network takes {channels}",
        )
    outputs = net.output_size(pre.length, len(pre.channels))
    if outputs != len(names):
        raise _bad(
            side, "class_names", f"names {len(names)} classes; the network has {outputs} outputs"
        )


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
        an ECSV recording) and then the counts network
        (:data:`rsolc.paths.FALLBACK_MODEL`: counts or magnitudes and the gap
        mask alone, for plain CSVs and MMT tracks).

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
        The recording to classify (:func:`rsolc.recordings.read_recording`).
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
