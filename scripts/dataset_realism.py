"""Realism figures of a simulated dataset (reported in docs/simulate_results.md).

Peak-SNR shares in the paper's Fig. 13a bins, the correlation of inactive
curves' signal with elevation (Fig. 7), magnitude-peak counts (Fig. 13b),
and the dominant period of constant-rate tumbles against 360/omega0.

Usage: .venv/bin/python scripts/dataset_realism.py data.h5
"""

from __future__ import annotations

import sys

import numpy as np

from rsolc.dataset.store import read_dataset

BINS = (0.0, 15.0, 20.0, 25.0, 30.0, np.inf)
LABELS = ("< 15", "15-20", "20-25", "25-30", ">= 30")


def main(path: str) -> None:
    d = read_dataset(path)
    names = d["class_names"]
    labels = d["labels"]
    peak = d["meta/peak_snr"]
    n = labels.size
    print(f"# {path}: {n} curves x {d['counts'].shape[1]} samples\n")
    print("## Peak SNR (Eq. 25) in the Fig. 13a bins\n")
    print("| bin | all curves | inactive |")
    print("|---|---|---|")
    inactive = labels == names.index("inactive")
    h_all = np.histogram(peak, BINS)[0] / n
    h_in = np.histogram(peak[inactive], BINS)[0] / max(1, inactive.sum())
    for lab, a, b in zip(LABELS, h_all, h_in, strict=True):
        print(f"| {lab} | {100 * a:.1f} % | {100 * b:.1f} % |")
    e = d["series/electrons"].astype(np.float64)
    el = d["series/elevation_deg"].astype(np.float64)
    r = [
        np.corrcoef(e[i], el[i])[0, 1]
        for i in np.flatnonzero(inactive)
        if np.std(e[i]) > 0 and np.std(el[i]) > 0
    ]
    r = np.array(r)
    print("\n## Inactive curves: signal against elevation (Fig. 7)\n")
    print(
        f"Pearson r of expected electrons with elevation over {r.size} inactive curves: "
        f"median {np.median(r):.2f}, {100 * np.mean(r > 0):.0f} % positive, "
        f"{100 * np.mean(r > 0.5):.0f} % above 0.5.\n"
    )
    print("## Magnitude peaks (Fig. 13b)\n")
    peaks = d["meta/n_magnitude_peaks"]
    print("| class | <= 1 peak | >= 2 peaks |")
    print("|---|---|---|")
    for c, name in enumerate(names):
        m = labels == c
        few, many = 100 * np.mean(peaks[m] <= 1), 100 * np.mean(peaks[m] >= 2)
        print(f"| {name} | {few:.0f} % | {many:.0f} % |")
    tumbling = np.flatnonzero((labels == names.index("tumbling")) & (d["meta/omega0_deg_s"] > 6))
    ok = 0
    for i in tumbling:
        x = e[i] - e[i].mean()
        ac = np.correlate(x, x, "full")[x.size - 1 :]
        period = 360.0 / d["meta/omega0_deg_s"][i]  # s
        lags = np.arange(ac.size) / 10.0
        lo = np.searchsorted(lags, 0.3 * period)
        hi = min(ac.size - 1, np.searchsorted(lags, 1.2 * period))
        if hi > lo:
            best = lags[lo + int(np.argmax(ac[lo:hi]))]
            ok += any(abs(best - f * period) < 0.05 * f * period for f in (0.5, 1.0))
    print(
        f"\nTumbles faster than 6 deg/s: the signal's autocorrelation peaks within 5 % of the "
        f"rotation period (or half of it, the box's symmetry) for {ok} of {tumbling.size} "
        f"({100 * ok / max(1, tumbling.size):.0f} %)."
    )


if __name__ == "__main__":
    main(sys.argv[1])
