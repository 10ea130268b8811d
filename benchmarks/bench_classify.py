"""Classifier throughput: the shipped models through the C++ forward pass.

Batch throughput (curves per second, after loading) of ``models/paper.keras``
and ``models/rsolc.keras`` on the same prepared curves in one run — the rsolc
network as shipped (time-symmetric: two forward passes per curve) and its
network alone (one pass) — and the cold-start wall time of ``rsolc classify``
on one shipped sample recording (a fresh process: imports, model load,
preprocessing, prediction).

Usage: .venv/bin/python benchmarks/bench_classify.py [--curves 1000] [--threads 2] [--json]
"""

from __future__ import annotations

import argparse
import functools
import json
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from rsolc.ml.classifier import load_classifier
from rsolc.paths import data_path, model_path
from timing import best_time, machine


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--curves", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    rng = np.random.default_rng(0)
    rows = []
    for name in ("paper.keras", "rsolc.keras"):
        clf = load_classifier(model_path(name))
        pre = clf.preprocessing
        # Standardised noise with a zero mask: the forward pass's cost does not
        # depend on the values.
        x = rng.standard_normal((args.curves, pre.length, len(pre.channels)))
        variants: list[tuple[str, Callable[..., Any]]] = [("as shipped", clf.probabilities)]
        if clf.time_symmetric:
            variants.append(("one pass", clf.forward))
        for label, fn in variants:
            t = best_time(functools.partial(fn, x, threads=args.threads), args.repeat)
            rows.append({"model": name, "variant": label, "curves_per_s": args.curves / t})

    sample = data_path("samples", "sample_3.ecsv")
    cli = [sys.executable, "-m", "rsolc_cli.main", "classify", str(sample)]
    cold = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        subprocess.run(cli, check=True, capture_output=True)
        cold.append(time.perf_counter() - t0)

    result = {
        "machine": machine(),
        "curves": args.curves,
        "threads": args.threads,
        "throughput": rows,
        "cold_start_s": {"min": min(cold), "max": max(cold), "file": Path(sample).name},
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(result["machine"])
    for r in rows:
        print(f"{r['model']:12s} {r['variant']:11s} {r['curves_per_s']:9.0f} curves/s")
    print(f"cold start, one file: {min(cold):.2f}-{max(cold):.2f} s")


if __name__ == "__main__":
    main()
