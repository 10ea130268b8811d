"""Proof of "behaviour unchanged" for a refactor.

Runs, with the rsolc of this tree, the outputs a refactor must not change and
compares them with the ones an earlier tree recorded:

* ``rsolc simulate -n 200 --seed 5``: every array of the HDF5 file, byte for byte;
* ``rsolc fit-curve`` on each shipped sample recording (its own class, the
  default search) and ``rsolc diagnose --attitude metadata`` on each, plus one
  ``diagnose --attitude fit`` with a small search: the JSON reports, equal
  key for key and value for value except ``elapsed_s`` (wall time).

Usage::

    .venv/bin/python scripts/check_unchanged.py record DIR   # on the tree before
    .venv/bin/python scripts/check_unchanged.py compare DIR  # on the tree after
    .venv/bin/python scripts/check_unchanged.py REFERENCE.h5 # the simulate check alone

``--only simulate|fit-curve|diagnose`` runs one part. Exits 1 on any difference.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = sorted((ROOT / "data" / "samples").glob("sample_*.ecsv"))
#: Keys whose values are wall time and may differ between runs.
TIMING_KEYS = frozenset({"elapsed_s"})
#: The small search of the one diagnose with a fitted attitude.
SMALL_SEARCH = ["--swarms", "2", "--particles", "16", "--iterations", "8"]


def _rsolc(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "rsolc_cli.main", *args], check=True)


def _sample_class(path: Path) -> str:
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("# - {class:"):
            return line.split(":", 1)[1].strip(" }")
    raise SystemExit(f"{path}: no class in its metadata")


def _simulate(out: Path, cache_dir: str | None) -> None:
    cmd = ["simulate", "-n", "200", "--seed", "5", "-o", str(out / "sim200.h5"), "-q"]
    _rsolc(*cmd, *(["--cache-dir", cache_dir] if cache_dir else []))


def _fit_curves(out: Path, cache_dir: str | None) -> None:
    for sample in SAMPLES:
        target = out / f"fit_{sample.stem}.json"
        _rsolc("fit-curve", str(sample), "--maneuver", _sample_class(sample), "--json", str(target))


def _diagnoses(out: Path, cache_dir: str | None) -> None:
    for sample in SAMPLES:
        target = out / f"diagnose_{sample.stem}.json"
        _rsolc("diagnose", str(sample), "--attitude", "metadata", "-q", "--json", str(target))
    first = SAMPLES[0]
    _rsolc(
        "diagnose", str(first), "--attitude", "fit", "--maneuver", _sample_class(first),
        *SMALL_SEARCH, "-q", "--json", str(out / f"diagnose_fit_{first.stem}.json"),
    )  # fmt: skip


PARTS = {"simulate": _simulate, "fit-curve": _fit_curves, "diagnose": _diagnoses}


def _produce(out: Path, only: str | None, cache_dir: str | None) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for name, part in PARTS.items():
        if only in (None, name):
            part(out, cache_dir)


def _without_timing(doc: Any) -> Any:
    if isinstance(doc, dict):
        return {k: _without_timing(v) for k, v in doc.items() if k not in TIMING_KEYS}
    if isinstance(doc, list):
        return [_without_timing(v) for v in doc]
    return doc


def _compare_h5(ref_path: Path, new_path: Path) -> bool:
    with h5py.File(ref_path, "r") as ref, h5py.File(new_path, "r") as new:
        names: list[str] = []
        ref.visit(lambda n: names.append(n) if isinstance(ref[n], h5py.Dataset) else None)
        bad = [n for n in names if n not in new or ref[n][...].tobytes() != new[n][...].tobytes()]
        same = np.array_equal(ref["counts"][...], new["counts"][...])
        print(f"simulate: counts byte-identical: {same}; arrays compared: {len(names)}")
        for n in bad:
            print(f"  differs: {n}")
        return same and not bad


def _compare_json(ref_path: Path, new_path: Path) -> bool:
    ref = _without_timing(json.loads(ref_path.read_text(encoding="utf-8")))
    new = _without_timing(json.loads(new_path.read_text(encoding="utf-8")))
    same = ref == new
    print(f"{ref_path.name}: {'identical' if same else 'DIFFERS'} (elapsed_s ignored)")
    if not same:
        for key in sorted(set(ref) | set(new)):
            if ref.get(key) != new.get(key):
                print(f"  differs: {key}")
    return same


def compare(reference: Path, only: str | None, cache_dir: str | None) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        _produce(out, only, cache_dir)
        ok = True
        for ref in sorted(reference.iterdir()):
            new = out / ref.name
            if not new.exists():
                continue
            ok &= _compare_h5(ref, new) if ref.suffix == ".h5" else _compare_json(ref, new)
        return 0 if ok else 1


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", help="record, compare, or a reference .h5 (simulate alone)")
    parser.add_argument("directory", nargs="?", type=Path)
    parser.add_argument("--only", choices=sorted(PARTS), default=None)
    parser.add_argument("--cache-dir", default=None)
    args = parser.parse_args()
    if args.action.endswith(".h5"):
        with tempfile.TemporaryDirectory() as tmp:
            _simulate(Path(tmp), args.cache_dir)
            return 0 if _compare_h5(Path(args.action), Path(tmp, "sim200.h5")) else 1
    if args.action not in ("record", "compare") or args.directory is None:
        parser.error("expected: record DIR, compare DIR, or REFERENCE.h5")
    if args.action == "record":
        _produce(args.directory, args.only, args.cache_dir)
        return 0
    return compare(args.directory, args.only, args.cache_dir)


if __name__ == "__main__":
    sys.exit(main())
