"""Peak memory of two big jobs: ``rsolc classify`` on 1,000 recordings and
``rsolc simulate -n 50000``.

Each job runs as a child process; its memory is sampled every 50 ms as the
sum of the resident set sizes of the whole process tree (the command and its
workers), and the peak is reported with the wall time. The 1,000 recordings
are copies of the shipped ECSV samples (data/samples), so classify reads
1,000 files.

Usage: .venv/bin/python benchmarks/bench_memory.py [--files 1000] [--curves 50000]
       [--workers 2] [--json]
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import psutil  # type: ignore[import-untyped]

from rsolc.paths import data_path
from timing import machine


def peak_tree_rss(cmd: list[str]) -> dict[str, Any]:
    """Run ``cmd``; the peak summed RSS of its process tree (MiB) and its wall time."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    root = psutil.Process(proc.pid)
    peak = 0
    while proc.poll() is None:
        try:
            tree = [root, *root.children(recursive=True)]
            peak = max(peak, sum(p.memory_info().rss for p in tree if p.is_running()))
        except psutil.NoSuchProcess:
            pass
        time.sleep(0.05)
    _, err = proc.communicate()
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}): {err.decode()[-500:]}")
    return {"peak_rss_mib": peak / 2**20, "wall_s": time.perf_counter() - t0}


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--files", type=int, default=1000)
    ap.add_argument("--curves", type=int, default=50000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rsolc = [sys.executable, "-m", "rsolc_cli.main"]
    out: dict[str, Any] = {"machine": machine()}
    with tempfile.TemporaryDirectory() as tmp:
        samples = sorted(Path(data_path("samples")).glob("*.ecsv"))
        files = []
        for i in range(args.files):
            target = Path(tmp, f"rec_{i:05d}.ecsv")
            shutil.copyfile(samples[i % len(samples)], target)
            files.append(str(target))
        out["classify"] = {"files": args.files, **peak_tree_rss([*rsolc, "classify", *files])}
        dataset = Path(tmp, "big.h5")
        cmd = [*rsolc, "simulate", "-n", str(args.curves), "--seed", "1", "-q"]
        cmd += ["--workers", str(args.workers), "-o", str(dataset)]
        out["simulate"] = {
            "curves": args.curves,
            "workers": args.workers,
            **peak_tree_rss(cmd),
            "file_mib": dataset.stat().st_size / 2**20,
        }
    if args.json:
        print(json.dumps(out, indent=2))
        return
    c, s = out["classify"], out["simulate"]
    print(
        f"classify {c['files']} recordings: peak {c['peak_rss_mib']:.0f} MiB, {c['wall_s']:.1f} s"
    )
    print(
        f"simulate -n {s['curves']} --workers {s['workers']}: peak {s['peak_rss_mib']:.0f} MiB "
        f"(process tree), {s['wall_s']:.1f} s, file {s['file_mib']:.0f} MiB   ({out['machine']})"
    )


if __name__ == "__main__":
    main()
