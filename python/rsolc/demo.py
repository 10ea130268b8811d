"""The main job on the shipped defaults: a small labelled dataset and its plots.

Simulates curves of the shipped CubeSat on real CryoSat-2 passes over
Atlanta (one year of the TLE history, so that the first run's pass search
is short), writes the dataset, its overview figure, one figure per class
and one ECSV recording, classifies every curve with the shipped model, and
prints true against predicted class.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rsolc.attitude.maneuvers import CLASS_NAMES

if TYPE_CHECKING:
    from rsolc.dataset.store import Dataset


@dataclass(frozen=True)
class CurveSummary:
    """One row of the main job's table."""

    index: int
    label: str
    kind: str
    omega0_deg_s: float
    max_elevation_deg: float
    peak_snr: float
    magnitude_peaks: int
    median_counts: float
    split: str
    predicted: str
    p_predicted: float

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class DemoResult:
    """What the main job made."""

    rows: list[CurveSummary]
    files: dict[str, str]


def run_demo(
    out_dir: str | Path = "out/demo",
    *,
    n_curves: int = 40,
    seed: int = 0,
    workers: int = 2,
    start: str = "2015-01-01T00:00:00Z",
    end: str = "2016-01-01T00:00:00Z",
    cache_dir: str | None = None,
    say: Any = None,
) -> DemoResult:
    """Simulate ``n_curves`` curves into ``out_dir`` and draw them.

    Returns the per-curve summary and the paths written.
    """
    from rsolc.dataset.draws import SimulationConfig
    from rsolc.dataset.jobs import prepare_job, simulate_dataset
    from rsolc.dataset.store import export_curve, load_curve, read_dataset
    from rsolc.plots.curves import plot_curve
    from rsolc.plots.dataset import plot_dataset

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    inputs = prepare_job(start=start, end=end, cache_dir=cache_dir, say=say or (lambda _: None))
    cfg = SimulationConfig(n_curves=n_curves, seed=seed)
    data_file = out / "demo.h5"
    simulate_dataset(
        cfg,
        inputs,
        data_file,
        workers=workers,
        overwrite=True,
        shard_size=max(4, n_curves // max(1, 2 * workers)),
    )
    data = read_dataset(data_file)
    predicted, confidence = _classify(data)
    files = {"dataset": str(data_file)}
    files["dataset_plot"] = str(plot_dataset(data, out / "dataset.png"))
    labels = data.labels
    for c, name in enumerate(data.class_names):
        idx = np.flatnonzero(labels == c)
        if idx.size:
            files[f"curve_{name}"] = str(
                plot_curve(load_curve(data_file, int(idx[0])), out / f"curve_{name}.png")
            )
    files["recording"] = str(export_curve(data_file, 0, out / "curve_0.ecsv", overwrite=True))
    rows = [
        CurveSummary(
            index=i,
            label=CLASS_NAMES[int(labels[i])],
            kind=data.meta("kind")[i].decode(),
            omega0_deg_s=float(data.meta("omega0_deg_s")[i]),
            max_elevation_deg=float(data.meta("max_elevation_deg")[i]),
            peak_snr=float(data.meta("peak_snr")[i]),
            magnitude_peaks=int(data.meta("n_magnitude_peaks")[i]),
            median_counts=float(np.median(data.counts[i])),
            split="test" if data.split[i] else "train",
            predicted=predicted[i],
            p_predicted=float(confidence[i]),
        )
        for i in range(n_curves)
    ]
    return DemoResult(rows, files)


def _classify(data: Dataset) -> tuple[list[str], Any]:
    """The shipped model's prediction for every curve of a dataset."""
    from rsolc.ml.classifier import load_classifier
    from rsolc.ml.preprocess import prepare
    from rsolc.paths import DEFAULT_MODEL, model_path

    clf = load_classifier(model_path(DEFAULT_MODEL))
    series = clf.preprocessing.dataset_series(data)
    p = clf.probabilities(prepare(data.counts.astype(np.float64), clf.preprocessing, series))
    return [clf.class_names[int(k)] for k in np.argmax(p, axis=1)], p.max(axis=1)
