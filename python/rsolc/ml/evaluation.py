"""Scoring a classifier on a dataset's test split (paper Figs. 12 and 13)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rsolc.errors import InputError
from rsolc.ml.classifier import load_classifier
from rsolc.ml.preprocess import prepare, random_gaps
from rsolc.rng import generator
from rsolc.vocabulary import SNR_BINS, SNR_LABELS

if TYPE_CHECKING:
    from rsolc.dataset.store import Dataset


def _accuracy(truth: NDArray[Any], pred: NDArray[Any]) -> float | None:
    """Share of correct predictions; None (JSON null) for no curves."""
    return float(np.mean(truth == pred)) if truth.size else None


def score(
    truth: NDArray[Any],
    pred: NDArray[Any],
    names: tuple[str, ...],
    peak_snr: NDArray[Any],
    peaks: NDArray[Any],
) -> dict[str, Any]:
    """Overall and per-class accuracy, the row-normalised confusion matrix
    (rows: truth, in ``names`` order) and inactive accuracy by peak-SNR bin and
    by the number of magnitude peaks."""
    k = len(names)
    confusion = np.zeros((k, k))
    for t, p in zip(truth, pred, strict=True):
        confusion[t, p] += 1
    rows = confusion.sum(axis=1, keepdims=True)
    inactive = truth == names.index("inactive")
    by_snr = {}
    for lo, hi, label in zip(SNR_BINS[:-1], SNR_BINS[1:], SNR_LABELS, strict=True):
        m = inactive & (peak_snr >= lo) & (peak_snr < hi)
        by_snr[label] = {"accuracy": _accuracy(truth[m], pred[m]), "curves": int(m.sum())}
    by_peaks = {}
    for label, m in (("<=1", inactive & (peaks <= 1)), (">=2", inactive & (peaks >= 2))):
        by_peaks[label] = {"accuracy": _accuracy(truth[m], pred[m]), "curves": int(m.sum())}
    return {
        "accuracy": _accuracy(truth, pred),
        "curves": int(truth.size),
        "class_order": list(names),
        "per_class": {
            n: float(confusion[i, i] / rows[i, 0]) if rows[i, 0] else float("nan")
            for i, n in enumerate(names)
        },
        "confusion": (confusion / np.where(rows > 0, rows, 1)).tolist(),
        "inactive_by_peak_snr": by_snr,
        "inactive_by_magnitude_peaks": by_peaks,
    }


#: Window lengths (s) of evaluate's accuracy against length (besides the whole curve).
LENGTHS_S = (20.0, 30.0, 60.0)


def accuracy_by_length(
    clf: Any,
    counts: NDArray[np.float64],
    truth: NDArray[Any],
    series: dict[str, NDArray[np.float64]],
    names: tuple[str, ...],
    lengths_s: tuple[float, ...],
    rng: np.random.Generator,
) -> dict[str, Any]:
    """Accuracy (overall, per class) on one window of each length per curve.

    A window of k samples at a random start is moved to the start of the
    model's input, the rest a gap, exactly as classify places a short
    recording; a time-symmetric model reverses only the window."""
    from rsolc.ml.preprocess import cut_windows

    pre = clf.preprocessing
    n, t = counts.shape
    out: dict[str, Any] = {}
    for length in lengths_s:
        k = min(t, round(length * pre.rate_hz) + 1)
        starts = rng.integers(0, t - k + 1, size=n)
        c = cut_windows(counts, starts, k)
        sv = {name: cut_windows(v, starts, k) for name, v in series.items()}
        ok = np.isfinite(c).sum(axis=1) >= pre.min_samples
        p = clf.probabilities(
            prepare(c[ok], pre, {q: v[ok] for q, v in sv.items()}),
            lengths=np.full(int(ok.sum()), k),
        )
        pred = np.argmax(p, axis=1)
        tr = truth[ok]
        out[f"{length:g}"] = {
            "accuracy": _accuracy(tr, pred),
            "curves": int(ok.sum()),
            "skipped_too_few_samples": int((~ok).sum()),
            "per_class": {nm: _accuracy(tr[tr == i], pred[tr == i]) for i, nm in enumerate(names)},
        }
    return out


def evaluate(
    model: str | Path,
    dataset: str | Path,
    *,
    gap_fraction: float = 0.2,
    seed: int = 0,
    split: NDArray[Any] | None = None,
    lengths_s: tuple[float, ...] = LENGTHS_S,
) -> dict[str, Any]:
    """Score a model on the dataset's stored test split, without and with gaps,
    and on shorter windows cut from it.

    The gapped run removes exactly ``gap_fraction`` of each curve's samples
    in 1–5 random runs (keyed by ``seed``) before the model sees it. For each
    of ``lengths_s``, every test curve is cut to one window of that length at
    a random start (keyed by ``seed``) and classified as ``classify`` would
    a recording that long (:func:`accuracy_by_length`).
    """
    from rsolc.dataset.store import read_dataset

    clf = load_classifier(model)
    data = read_dataset(dataset)
    _check_independent(clf.meta, data, dataset)
    names = data.class_names
    test = np.flatnonzero((data.split if split is None else np.asarray(split)) == 1)
    if test.size == 0:
        raise InputError("the test split is empty: no curve to score", path=dataset)
    counts = data.counts[test].astype(np.float64)
    truth = data.labels[test].astype(np.int64)
    series = clf.preprocessing.dataset_series(data, test)
    p_test = clf.probabilities(prepare(counts, clf.preprocessing, series))
    pred = np.argmax(p_test, axis=1)
    result = score(
        truth, pred, names, data.meta("peak_snr")[test], data.meta("n_magnitude_peaks")[test]
    )
    gapped = random_gaps(counts, generator(seed, 0, "evaluation-gaps"), gap_fraction, exact=True)
    pred_gap = np.argmax(clf.probabilities(prepare(gapped, clf.preprocessing, series)), axis=1)
    result["with_gaps"] = {
        "gap_fraction": gap_fraction,
        "accuracy": _accuracy(truth, pred_gap),
        "drop_points": 100 * (result["accuracy"] - _accuracy(truth, pred_gap)),
    }
    if clf.meta.get("reference"):
        from rsolc.ml.ood import flagged_share

        mag = np.asarray(data.series("magnitude")[test], dtype=np.float64)
        result["flagged_unlike_training"] = flagged_share(
            counts,
            np.where(np.isfinite(mag), mag, np.nan),
            p_test,
            clf.meta["reference"],
        )
    result["by_length"] = accuracy_by_length(
        clf, counts, truth, series, names, lengths_s, generator(seed, 0, "evaluation-windows")
    )
    result["model"] = str(model)
    result["arch"] = clf.meta.get("arch")
    result["dataset"] = str(dataset)
    result["training_dataset"] = {
        "file": clf.meta.get("dataset"),
        "sha256": clf.meta.get("dataset_sha256"),
        "seed": (clf.meta.get("dataset_config") or {}).get("seed"),
    }
    return result


def _check_independent(meta: dict[str, Any], data: Dataset, dataset: str | Path) -> None:
    """Refuse a test split that may hold the model's training curves.

    Curve i of a dataset is drawn from the key (seed, i): two datasets drawn
    with the same seed share their first curves, but split them differently
    unless every setting is the same (then they are the same dataset). A model
    trained on one may be scored on the other only if the seeds differ."""

    from rsolc.dataset.draws import SimulationConfig

    trained = meta.get("dataset_config")
    if data.config is None or not isinstance(trained, dict):
        return
    this = json.loads(data.config.to_json())
    # Through the config type, so keys added since (e.g. effects) get their defaults.
    trained = json.loads(SimulationConfig.from_json(json.dumps(trained)).to_json())
    if trained != this and trained.get("seed") == this["seed"]:
        raise InputError(
            f"the model was trained on another dataset drawn with the same seed "
            f"({this['seed']}), so this test split may hold its training curves; "
            "score it on its own dataset or on one drawn with another --seed",
            path=dataset,
        )


def plot_evaluation(result: dict[str, Any], path: str | Path) -> Path:
    """The confusion matrix (Fig. 12) and inactive accuracy by peak SNR and
    by magnitude peaks (Fig. 13)."""
    from rsolc.plots.common import _pyplot, save_figure

    plt = _pyplot()
    names = result["class_order"]
    cm = np.array(result["confusion"])
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5), gridspec_kw={"width_ratios": [1.2, 1, 0.6]})
    im = axes[0].imshow(cm, vmin=0, vmax=1, cmap="Blues")
    for i in range(len(names)):
        for j in range(len(names)):
            axes[0].text(
                j,
                i,
                f"{cm[i, j]:.2f}",
                ha="center",
                va="center",
                color="white" if cm[i, j] > 0.5 else "black",
            )
    axes[0].set_xticks(range(len(names)), names, rotation=30)
    axes[0].set_yticks(range(len(names)), names)
    axes[0].set_xlabel("predicted")
    axes[0].set_ylabel("true")
    axes[0].set_title(f"{result.get('arch')}: accuracy {100 * result['accuracy']:.1f} %")
    fig.colorbar(im, ax=axes[0], fraction=0.046)
    for ax, key, title in (
        (axes[1], "inactive_by_peak_snr", "inactive: by peak SNR"),
        (axes[2], "inactive_by_magnitude_peaks", "inactive: by peaks"),
    ):
        bins = result[key]
        labels = list(bins)
        acc = [100 * (bins[b]["accuracy"] or 0.0) for b in labels]
        ax.bar(labels, acc, color="C1")
        for x, (b, a) in enumerate(zip(labels, acc, strict=True)):
            ax.text(x, a + 1, f"{a:.0f} %\n(n={bins[b]['curves']})", ha="center", fontsize=8)
        ax.set_ylim(0, 115)
        ax.set_ylabel("accuracy [%]")
        ax.set_title(title)
    fig.tight_layout()
    return save_figure(fig, path)


def evaluate_splits(
    model: str | Path, dataset: str | Path, splits: int, *, seed: int = 0, on_split: Any = None
) -> dict[str, Any]:
    """Retrain ``model``'s architecture with its settings on ``splits`` random
    stratified 80/20 splits of the dataset and score each on its own test
    part: the mean and standard deviation of the accuracies (the paper
    quotes ±7.5 %)."""
    import tempfile

    from rsolc.dataset.draws import stratified_split
    from rsolc.dataset.store import read_dataset
    from rsolc.ml.architectures import Hyper
    from rsolc.ml.classifier import read_sidecar
    from rsolc.ml.training import export_model, train

    meta = read_sidecar(model)
    hyper = Hyper(**meta["hyper"])
    labels = read_dataset(dataset)["labels"]
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(splits):
            split = stratified_split(
                labels, int(generator(seed, k, "resplit").integers(2**31)), 0.2
            )
            path = Path(tmp) / f"split{k}.keras"
            train(dataset, path, arch=meta["arch"], hyper=hyper, seed=seed + k, split=split)
            export_model(path)
            runs.append(evaluate(path, dataset, seed=seed, split=split))
            if on_split is not None:
                on_split(k + 1, runs[-1])
    acc = np.array([r["accuracy"] for r in runs])
    names = runs[0]["class_order"]
    per_class = {n: np.array([r["per_class"][n] for r in runs], dtype=float) for n in names}
    return {
        "splits": splits,
        "arch": meta["arch"],
        "accuracy_mean": float(acc.mean()),
        "accuracy_std": float(acc.std(ddof=1)) if splits > 1 else 0.0,
        "accuracies": acc.tolist(),
        "per_class_mean": {n: float(v.mean()) for n, v in per_class.items()},
        "per_class_std": {
            n: float(v.std(ddof=1)) if splits > 1 else 0.0 for n, v in per_class.items()
        },
    }
