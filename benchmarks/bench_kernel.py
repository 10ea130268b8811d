"""Light-curve kernel throughput: the C++ engine against the NumPy reference.

Times ``_core.reflected_intensity`` and ``rsolc.reference.reflected_intensity``
on the same inputs in one run, for two meshes:

* ``random-200``: 200 facets with distinct random normals and the three
  Table 2 materials, the per-facet throughput of the kernel (nothing to
  merge);
* ``cubesat``: the shipped 220-facet CubeSat, whose flat faces the engine
  merges into one facet per (normal, material) — what a user gets.

Facet-samples per second count the mesh's facets as loaded. Random body-frame
Sun and observer directions; the reference gets one 1200-sample curve at a
time (it forms (N, F) arrays), the engine all curves in one call.

Usage: .venv/bin/python benchmarks/bench_kernel.py [--samples 1200] [--curves 20] [--json]
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc import _core, reference
from rsolc.paths import DEFAULT_MATERIALS, DEFAULT_MESH, data_path
from rsolc.reflectance.materials import load_material_table
from rsolc.reflectance.satellite import load_satellite
from timing import best_time, machine


def unit(rng: np.random.Generator, k: int) -> NDArray[np.float64]:
    v = rng.standard_normal((k, 3))
    return np.ascontiguousarray(v / np.linalg.norm(v, axis=1)[:, None])


def dense_numpy(
    normals: NDArray[np.float64],
    areas: NDArray[np.float64],
    material: NDArray[np.int32],
    params: NDArray[np.float64],
    sun: NDArray[np.float64],
    obs: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The same intensity written plainly: every (sample, facet) pair, then masked.

    This is the straightforward vectorised form (the kind ERRATA's 4.6e6/s
    figure measures); ``rsolc.reference`` is cleverer and evaluates only the
    pairs facing both directions.
    """
    p = params[material]  # (F, 8)
    n, k, sigma, psi, omega, b, rho_d, rho_v = (p[:, i] for i in range(8))
    ci = sun @ normals.T
    cr = obs @ normals.T
    s_plus = sun + obs
    norm = np.linalg.norm(s_plus, axis=1)
    half = s_plus / norm[:, None]
    cos_b = 0.5 * norm
    beta = np.arctan2(np.linalg.norm(sun - obs, axis=1), norm)
    index2 = (n + 1j * k) ** 2
    w = np.sqrt(index2[None, :] - (1.0 - cos_b**2)[:, None])
    c = cos_b[:, None]
    rs = (c - w) / (c + w)
    rp = (index2 * c - w) / (index2 * c + w)
    fresnel = 0.5 * (np.abs(rs) ** 2 + np.abs(rp) ** 2)
    q = np.sum((normals[None, :, :] - half[:, None, :]) ** 2, axis=2)
    cos_n = 1.0 - 0.5 * q
    sin2_n = q - 0.25 * q * q
    ratio = 2.0 * np.arcsin(0.5 * np.sqrt(q)) / omega
    shadow = (1.0 + ratio * np.exp(-2.0 * beta[:, None] / psi)) / (1.0 + ratio)
    spec = fresnel * b * shadow * cos_n / (4.0 * (sigma**2 * cos_n**2 + sin2_n))
    with np.errstate(divide="ignore", invalid="ignore"):
        term = spec + (rho_d + rho_v / (ci + cr)) * ci * cr
    lit = (ci > 0.0) & (cr > 0.0)
    return np.asarray(np.sum(np.where(lit, areas * term, 0.0), axis=1), dtype=np.float64)


def measure(
    name: str,
    normals: NDArray[np.float64],
    areas: NDArray[np.float64],
    material: NDArray[np.int32],
    params: NDArray[np.float64],
    sun: NDArray[np.float64],
    obs: NDArray[np.float64],
    per_curve: int,
    args: argparse.Namespace,
) -> dict[str, Any]:
    def engine(merge: bool = True) -> tuple[NDArray[np.float64], ...]:
        return _core.reflected_intensity(
            normals, areas, material, params, sun, obs, args.threads, merge
        )

    ref_sun, ref_obs = sun[:per_curve], obs[:per_curve]

    def ref() -> tuple[NDArray[np.float64], ...]:
        return reference.reflected_intensity(normals, areas, material, params, ref_sun, ref_obs)

    t_engine = best_time(engine, args.repeat)
    t_unmerged = best_time(lambda: engine(False), args.repeat)
    t_ref = best_time(ref, args.repeat)
    t_dense = best_time(
        lambda: dense_numpy(normals, areas, material, params, ref_sun, ref_obs), args.repeat
    )
    dense = dense_numpy(normals, areas, material, params, ref_sun, ref_obs)
    e_int = engine()[0][:per_curve]
    r_int = ref()[0]
    mask = r_int > 0
    rel = float(np.max(np.abs(e_int[mask] - r_int[mask]) / r_int[mask]))
    rel_dense = float(np.max(np.abs(dense[mask] - r_int[mask]) / r_int[mask]))
    f = normals.shape[0]
    rate_engine = f * sun.shape[0] / t_engine
    rate_unmerged = f * sun.shape[0] / t_unmerged
    rate_ref = f * per_curve / t_ref
    rate_dense = f * per_curve / t_dense
    return {
        "mesh": name,
        "facets": f,
        "samples": sun.shape[0],
        "engine_facet_samples_per_s": rate_engine,
        "engine_unmerged_facet_samples_per_s": rate_unmerged,
        "reference_facet_samples_per_s": rate_ref,
        "ratio": rate_engine / rate_ref,
        "ratio_unmerged": rate_unmerged / rate_ref,
        "dense_numpy_facet_samples_per_s": rate_dense,
        "ratio_vs_dense": rate_engine / rate_dense,
        "ratio_unmerged_vs_dense": rate_unmerged / rate_dense,
        "max_relative_difference": rel,
        "dense_max_relative_difference": rel_dense,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--samples", type=int, default=1200, help="samples per curve")
    ap.add_argument("--curves", type=int, default=20, help="curves per engine call")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", type=int, default=0, help="engine threads (0 = all cores)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    rng = np.random.default_rng(1)
    n = args.samples * args.curves
    sun, obs = unit(rng, n), unit(rng, n)
    model = load_satellite(
        data_path(DEFAULT_MESH), load_material_table(data_path(DEFAULT_MATERIALS))
    )
    params = model.materials.parameters()
    f = 200
    rows = [
        measure(
            "random-200",
            unit(rng, f),
            np.full(f, 1e-3),
            (np.arange(f) % 3).astype(np.int32),
            params,
            sun,
            obs,
            args.samples,
            args,
        ),
        measure(
            "cubesat",
            model.normals,
            model.areas,
            model.material_index,
            params,
            sun,
            obs,
            args.samples,
            args,
        ),
    ]
    meta = {
        "threads": args.threads or _core.default_threads(),
        "machine": machine(),
    }
    if args.json:
        print(json.dumps({"results": rows, **meta}, indent=2))
        return
    print(f"engine threads = {meta['threads']}; {meta['machine']}")
    print("facet-samples per second; ratios are engine / NumPy in the same run")
    for r in rows:
        print(f"{r['mesh']} ({r['facets']} facets, {r['samples']} samples):")
        print(f"  engine (merged)     {r['engine_facet_samples_per_s']:10.3e}")
        print(f"  engine (unmerged)   {r['engine_unmerged_facet_samples_per_s']:10.3e}")
        print(
            f"  rsolc.reference     {r['reference_facet_samples_per_s']:10.3e}   ratio"
            f" {r['ratio']:6.1f}x merged, {r['ratio_unmerged']:6.1f}x unmerged"
        )
        print(
            f"  dense NumPy         {r['dense_numpy_facet_samples_per_s']:10.3e}   ratio"
            f" {r['ratio_vs_dense']:6.1f}x merged, {r['ratio_unmerged_vs_dense']:6.1f}x unmerged"
        )
        print(
            f"  max relative difference from rsolc.reference: engine"
            f" {r['max_relative_difference']:.1e}, dense {r['dense_max_relative_difference']:.1e}"
        )


if __name__ == "__main__":
    main()
