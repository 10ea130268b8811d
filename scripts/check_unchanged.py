"""Proof of "behaviour unchanged" for a refactor: the counts of
``rsolc simulate -n 200 --seed 5`` against a reference file, byte for byte.

Usage: .venv/bin/python scripts/check_unchanged.py REFERENCE.h5 [--cache-dir DIR]

Simulates the same dataset with this tree into a temporary file and compares
the ``counts`` arrays (and the labels, split and every series) with the
reference written by an earlier tree. Exits 1 on any difference.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import h5py
import numpy as np


def _bytes(ds: h5py.Dataset) -> bytes:
    return bytes(ds[...].tobytes())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reference", type=Path)
    parser.add_argument("--cache-dir", default=None)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp, "sim200.h5")
        cmd = [sys.executable, "-m", "rsolc_cli.main", "simulate", "-n", "200", "--seed", "5"]
        cmd += ["-o", str(out), "-q"]
        if args.cache_dir:
            cmd += ["--cache-dir", args.cache_dir]
        subprocess.run(cmd, check=True)
        with h5py.File(args.reference, "r") as ref, h5py.File(out, "r") as new:
            names: list[str] = []
            ref.visit(lambda n: names.append(n) if isinstance(ref[n], h5py.Dataset) else None)
            bad = [
                n for n in names if n not in new or ref[n][...].tobytes() != new[n][...].tobytes()
            ]
            same_counts = ref["counts"][...].tobytes() == new["counts"][...].tobytes()
            print(f"counts byte-identical: {same_counts}; arrays compared: {len(names)}")
            for n in bad:
                print(f"  differs: {n}")
            if not np.array_equal(ref["counts"][...], new["counts"][...]) or bad:
                return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
