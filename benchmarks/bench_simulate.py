"""Dataset generation: `rsolc simulate` with the engine, and the same curves
through the NumPy reference, in one run; plus the pass search over the
shipped TLE history.

The engine side runs the real job (``simulate_dataset``: shards, worker
processes, HDF5 assembly) for the paper-size dataset once the passes are
cached. The reference side computes the same curves (same draws, same
geometry) with ``rsolc.reference`` in place of the C++ engine, on a subset
(it is slow), and the ratio compares curves per second.

Usage: .venv/bin/python benchmarks/bench_simulate.py [-n 7500] [--workers 2]
       [--reference-curves 200] [--pass-search] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
import types
from pathlib import Path
from typing import Any

import numpy as np

from rsolc import pipeline, reference
from rsolc.attitude import models as attitude_models
from rsolc.dataset.block import simulate_block
from rsolc.dataset.draws import SimulationConfig, usable_passes
from rsolc.dataset.jobs import prepare_job, simulate_dataset
from rsolc.noise import counts
from rsolc.reflectance import satellite


def reference_core() -> types.SimpleNamespace:
    """The engine's interface, implemented by rsolc.reference (one curve at a time)."""

    def reflected_intensity(normals, areas, mat, params, sun, obs, threads=0):  # type: ignore[no-untyped-def]
        outs = [
            reference.reflected_intensity(normals, areas, mat, params, s, o)
            for s, o in zip(sun, obs, strict=True)
        ]
        return tuple(np.stack([o[k] for o in outs]) for k in range(3))

    def expected_signal(i, r, z, w, a, ill, tel, atm, threads=0):  # type: ignore[no-untyped-def]
        t = {k: getattr(tel, k) for k in dir(tel) if not k.startswith("_") and k != "validate"}
        m = {k: getattr(atm, k) for k in dir(atm) if not k.startswith("_") and k != "validate"}
        return reference.expected_signal(i, r, z, w, a, ill, t, m)

    def digital_counts(mean, var, seed, first, well, bits, threads=0):  # type: ignore[no-untyped-def]
        rows = [
            reference.digital_counts(mean[c], var[c], seed, first + c, well, bits)
            for c in range(mean.shape[0])
        ]
        return np.stack([r[0] for r in rows]), np.stack([r[1] for r in rows])

    def rotate_to_mesh_frame(axis, initial, angle, vectors):  # type: ignore[no-untyped-def]
        return reference.rotate_to_mesh_frame(axis, initial, angle, vectors)

    def rotate_pairs_to_mesh_frame(axes, initials, angles, a, b, threads=0):  # type: ignore[no-untyped-def]
        pairs = [
            tuple(
                reference.rotate_to_mesh_frame(axes[c], initials[c], angles[c], v[c])
                for v in (a, b)
            )
            for c in range(len(axes))
        ]
        return np.stack([p[0] for p in pairs]), np.stack([p[1] for p in pairs])

    return types.SimpleNamespace(
        reflected_intensity=reflected_intensity,
        expected_signal=expected_signal,
        digital_counts=digital_counts,
        rotate_to_mesh_frame=rotate_to_mesh_frame,
        rotate_pairs_to_mesh_frame=rotate_pairs_to_mesh_frame,
        apparent_magnitude=reference.apparent_magnitude,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("-n", type=int, default=7500)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--reference-curves", type=int, default=200)
    ap.add_argument(
        "--pass-search",
        action="store_true",
        help="also time the uncached pass search over the whole TLE history",
    )
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    out: dict[str, Any] = {
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, {platform.platform()}"
    }
    if args.pass_search:
        with tempfile.TemporaryDirectory() as cache:
            t0 = time.perf_counter()
            inputs = prepare_job(cache_dir=cache)
            out["pass_search_s"] = time.perf_counter() - t0
    inputs = prepare_job()  # the default cache: computed once, then read
    cfg = SimulationConfig(n_curves=args.n, seed=1)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        simulate_dataset(cfg, inputs, Path(tmp) / "data.h5", workers=args.workers)
        out["engine_s"] = time.perf_counter() - t0
        out["engine_file_mb"] = (Path(tmp) / "data.h5").stat().st_size / 1e6
    out["curves"] = args.n
    out["workers"] = args.workers
    engine_block, ref_block = _same_block_both_ways(inputs, cfg, args.reference_curves, out)
    e, r = engine_block["series/electrons"], ref_block["series/electrons"]
    out["engine_curves_per_s"] = args.n / out["engine_s"]
    out["reference_curves_per_s"] = out["reference_curves"] / out["reference_s"]
    out["ratio"] = out["engine_curves_per_s"] / out["reference_curves_per_s"]
    out["max_relative_difference_electrons"] = float(np.max(np.abs(e - r) / np.maximum(r, 1e-30)))
    out["counts_equal_fraction"] = float(np.mean(engine_block["counts"] == ref_block["counts"]))
    if args.json:
        print(json.dumps(out, indent=2))
        return
    _print(out, args, cfg)


def _same_block_both_ways(
    inputs: Any, cfg: SimulationConfig, k: int, out: dict[str, Any]
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The same k curves in one process on one thread: engine, then reference."""
    from rsolc.dataset.jobs import _load

    state = _load(inputs)
    usable = usable_passes(state["catalog"], cfg.duration_s)

    def block(count: int) -> tuple[dict[str, Any], float]:
        t0 = time.perf_counter()
        result = simulate_block(
            0,
            count,
            cfg,
            state["catalog"],
            state["model"],
            state["telescope"],
            state["site"],
            usable=usable,
            threads=1,
        )
        return result, time.perf_counter() - t0

    block(4)  # warm-up (imports)
    engine_block, t_engine_block = block(k)
    # The engine is reached through the pipeline's stages: the kernel
    # (reflectance), the signal chain (pipeline), the noise and the attitude.
    modules = (pipeline, satellite, counts, attitude_models)
    saved = [vars(m)["_core"] for m in modules]
    for m in modules:
        vars(m)["_core"] = reference_core()
    try:
        ref_block, t_ref = block(k)
    finally:
        for m, core in zip(modules, saved, strict=True):
            vars(m)["_core"] = core
    out["reference_curves"] = k
    out["reference_s"] = t_ref
    out["engine_block_s"] = t_engine_block
    out["block_ratio"] = t_ref / t_engine_block
    return engine_block, ref_block


def _print(out: dict[str, Any], args: argparse.Namespace, cfg: SimulationConfig) -> None:
    k, t_ref, t_engine_block = out["reference_curves"], out["reference_s"], out["engine_block_s"]
    if "pass_search_s" in out:
        print(f"pass search over the shipped TLE history (uncached): {out['pass_search_s']:.1f} s")
    print(
        f"engine:    {args.n} curves x {cfg.n_samples} samples in {out['engine_s']:.1f} s "
        f"({args.workers} workers, passes cached; file {out['engine_file_mb']:.0f} MB)"
    )
    print(f"reference: {k} curves in {t_ref:.1f} s")
    print(
        f"same {k} curves in one process on one thread: engine {t_engine_block:.2f} s, "
        f"reference {t_ref:.2f} s: {out['block_ratio']:.1f}x"
    )
    print(
        f"whole job against the reference: {out['ratio']:.1f}x in curves/s; electrons agree to "
        f"{out['max_relative_difference_electrons']:.1e}, counts equal for "
        f"{100 * out['counts_equal_fraction']:.2f} % of samples   ({out['machine']})"
    )


if __name__ == "__main__":
    main()
