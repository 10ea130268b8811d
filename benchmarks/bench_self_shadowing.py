"""Cost of self_shadowing on a 10^4-facet non-convex mesh, once its masks exist.

The mesh: two icospheres of 5,120 facets each (10,240 in all, every normal
distinct, so the kernel's merging of parallel facets does not help either
side), 1.5 radii apart: each shadows the other. Times the kernel (intensity,
area per material, projected area) for the same random Sun and observer
directions with and without the masks, one thread, best of --repeat; the
masks' one-off cost is reported apart.

Usage: .venv/bin/python benchmarks/bench_self_shadowing.py [--samples 12000] [--repeat 5] [--json]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from rsolc import load_material_table, load_satellite
from rsolc.paths import DEFAULT_MATERIALS, data_path
from rsolc.physics.self_shadowing import MASKS, shadowed_reflection
from timing import best_time, machine


def icosphere(level: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (unit sphere) and triangles of a subdivided icosahedron (20 * 4^level)."""
    t = (1.0 + 5.0**0.5) / 2.0
    v = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t]]
    v += [[0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]]
    f = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4]]
    f += [[11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8]]
    f += [[3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]]
    verts = [np.array(p, dtype=float) / np.linalg.norm(p) for p in v]
    faces = f

    def mid(a: int, b: int, cache: dict[tuple[int, int], int]) -> int:
        key = (min(a, b), max(a, b))
        if key not in cache:
            m = verts[a] + verts[b]
            verts.append(m / np.linalg.norm(m))
            cache[key] = len(verts) - 1
        return cache[key]

    for _ in range(level):
        cache: dict[tuple[int, int], int] = {}
        new = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b, cache), mid(b, c, cache), mid(c, a, cache)
            new += [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
        faces = new
    return np.array(verts), np.array(faces)


def dumbbell_obj(level: int = 4) -> str:
    v, f = icosphere(level)
    lines = []
    for shift in (0.0, 3.0):
        for p in v:
            lines.append(f"v {p[0] + shift:.9g} {p[1]:.9g} {p[2]:.9g}")
    lines.append("usemtl aluminum")
    for k in range(2):
        base = 1 + k * len(v)
        lines += [f"f {a + base} {b + base} {c + base}" for a, b, c in f]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--samples", type=int, default=12000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "dumbbell.obj"
        path.write_text(dumbbell_obj(), encoding="ascii")
        model = load_satellite(path, load_material_table(data_path(DEFAULT_MATERIALS)))
    rng = np.random.default_rng(0)
    sun = rng.normal(size=(args.samples, 3))
    obs = rng.normal(size=(args.samples, 3))
    sun /= np.linalg.norm(sun, axis=1)[:, None]
    obs /= np.linalg.norm(obs, axis=1)[:, None]
    t0 = time.perf_counter()
    MASKS.get(model, threads=0)
    masks_s = time.perf_counter() - t0
    plain = best_time(lambda: model.reflect(sun, obs, 1), args.repeat)
    shadow = best_time(lambda: shadowed_reflection(model, sun, obs, 1), args.repeat)
    out = {
        "machine": machine(),
        "facets": model.n_facets,
        "samples": args.samples,
        "masks_s_all_cores": masks_s,
        "kernel_s": plain,
        "kernel_shadowed_s": shadow,
        "ratio": shadow / plain,
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return
    print(f"{model.n_facets} facets, {args.samples} samples, one thread, best of {args.repeat}")
    print(f"  masks (once, all cores)  {masks_s:.2f} s")
    print(f"  kernel                   {plain:.3f} s")
    print(f"  kernel + self_shadowing  {shadow:.3f} s   ratio {shadow / plain:.2f}x")
    print(f"  ({out['machine']})")


if __name__ == "__main__":
    main()
