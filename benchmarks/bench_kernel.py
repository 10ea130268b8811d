"""Light-curve kernel throughput: the C++ engine against the NumPy reference.

Times ``_core.reflected_intensity`` and ``rsolc.reference.reflected_intensity``
on the same inputs (the shipped CubeSat, random body-frame Sun and observer
directions) in one run, and prints facet-samples per second, the ratio and
the largest relative difference.

Usage: .venv/bin/python benchmarks/bench_kernel.py [--samples 1200] [--curves 20] [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from rsolc import _core, reference
from rsolc.materials import load_material_table
from rsolc.model import load_satellite
from rsolc.paths import DEFAULT_MATERIALS, DEFAULT_MESH, data_path


def best_time(fn, repeat: int) -> float:  # type: ignore[no-untyped-def]
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1200)
    ap.add_argument("--curves", type=int, default=20, help="curves per engine call")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", type=int, default=0, help="engine threads (0 = all cores)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    model = load_satellite(
        data_path(DEFAULT_MESH), load_material_table(data_path(DEFAULT_MATERIALS))
    )
    params = model.materials.parameters()
    rng = np.random.default_rng(1)
    n = args.samples * args.curves

    def unit(k: int) -> np.ndarray:
        v = rng.standard_normal((k, 3))
        return v / np.linalg.norm(v, axis=1)[:, None]

    sun, obs = unit(n), unit(n)
    engine = lambda: _core.reflected_intensity(  # noqa: E731
        model.normals, model.areas, model.material_index, params, sun, obs, args.threads
    )
    # The reference forms (N, F) arrays: feed it one curve at a time, as a user would.
    ref_sun, ref_obs = sun[: args.samples], obs[: args.samples]
    ref = lambda: reference.reflected_intensity(  # noqa: E731
        model.normals, model.areas, model.material_index, params, ref_sun, ref_obs
    )
    t_engine = best_time(engine, args.repeat)
    t_ref = best_time(ref, args.repeat)
    e_int = engine()[0][: args.samples]
    r_int = ref()[0]
    mask = r_int > 0
    rel = float(np.max(np.abs(e_int[mask] - r_int[mask]) / r_int[mask]))
    f = model.n_facets
    rate_engine = f * n / t_engine
    rate_ref = f * args.samples / t_ref
    result = {
        "facets": f,
        "samples": n,
        "engine_facet_samples_per_s": rate_engine,
        "reference_facet_samples_per_s": rate_ref,
        "ratio": rate_engine / rate_ref,
        "max_relative_difference": rel,
        "threads": args.threads or _core.default_threads(),
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, {platform.platform()}",
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"kernel: {f} facets x {n} samples, engine threads = {result['threads']}")
    print(f"  engine    {rate_engine:11.3e} facet-samples/s")
    print(f"  reference {rate_ref:11.3e} facet-samples/s")
    print(f"  ratio     {result['ratio']:11.1f} x   max relative difference {rel:.1e}")


if __name__ == "__main__":
    main()
