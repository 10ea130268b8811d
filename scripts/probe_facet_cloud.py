"""Write a 'facet cloud' probe mesh: a mesh with every triangle turned about its
own centroid by an independent, uniformly random rotation.

Areas and materials stay; only the facet orientations change (as many
orientations as triangles). Used to test whether the shipped CubeSat's six
face orientations are why non-rotating curves never glint (models/README.md:
they are not). A probe, not a physical satellite: the result is not closed.

Usage:
  .venv/bin/python scripts/probe_facet_cloud.py data/meshes/range_a_1p5u.obj cloud.obj --seed 7
  .venv/bin/rsolc simulate -n 7500 --seed 1 --mesh cloud.obj -o cloud.h5 --workers 2

The .mtl file named by the source mesh must sit beside the output.
"""

from __future__ import annotations

import argparse
import itertools
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation


def facet_cloud(lines: list[str], seed: int) -> list[str]:
    """OBJ lines of the probe: each face fanned into triangles, each triangle
    rotated about its centroid; ``mtllib`` and ``usemtl`` lines kept in order."""
    vertices = np.array(
        [[float(t) for t in ln.split()[1:4]] for ln in lines if ln.startswith("v ")]
    )
    rng = np.random.default_rng(seed)
    out: list[str] = []
    faces: list[str] = []
    n = 0
    for ln in lines:
        if ln.startswith(("mtllib", "usemtl")):
            (out if ln.startswith("mtllib") else faces).append(ln)
        elif ln.startswith("f "):
            idx = [int(t.split("/")[0]) - 1 for t in ln.split()[1:]]
            for a, b in itertools.pairwise(idx[1:]):
                tri = vertices[[idx[0], a, b]]
                c = tri.mean(axis=0)
                turned = (tri - c) @ Rotation.random(random_state=rng).as_matrix().T + c
                out += ["v {:.6f} {:.6f} {:.6f}".format(*p) for p in turned]
                faces.append(f"f {n + 1} {n + 2} {n + 3}")
                n += 3
    return out + faces


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mesh", type=Path)
    ap.add_argument("output", type=Path)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    lines = args.mesh.read_text(encoding="utf-8").splitlines()
    args.output.write_text("\n".join(facet_cloud(lines, args.seed)) + "\n", encoding="utf-8")
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
