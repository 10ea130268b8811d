"""``self_shadowing``: facets shadowed from the Sun or hidden from the observer by other
parts of a non-convex mesh (reflectance stage).

The paper's kernel (Eq. 9) counts every facet that faces both the Sun and
the observer, which is right for a convex body only. Per-sample ray casting
inside a fit is too slow (≈ 10⁷ rays a curve), so each facet gets, once per
mesh, a visibility bitmask over a cube-map grid of body-frame directions
(GRID_N² cells a face, 6 faces: ≈ 10⁴ directions): bit s is set when its
sample point s (8 per facet), moved off the surface, sees that direction
without the ray striking the mesh (Embree, in the C++ core). The kernel
then weights each facet's area by the share of its points both lit and
seen, with bilinear weights over the four grid cells around the Sun's and
the observer's directions (docs/physics.md §19). Masks are kept in memory
per mesh for the life of the process.
"""

from __future__ import annotations

import dataclasses
import threading
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc import _core
from rsolc.errors import InputError
from rsolc.physics.registry import Effect, Signature, register

#: Cells along each edge of a cube face: 6 · 41² = 10 086 directions.
GRID_N = 41


def open_edges(corners: NDArray[np.float64]) -> int:
    """Edges of the triangle soup not shared by exactly two triangles (0: a closed
    surface), vertices welded at 1e-6 of the mesh's extent."""
    c = np.asarray(corners, dtype=np.float64).reshape(-1, 3)
    extent = float(np.ptp(c, axis=0).max()) or 1.0
    key = np.round(c / (1e-6 * extent)).astype(np.int64)
    _, vertex = np.unique(key, axis=0, return_inverse=True)
    tri = vertex.reshape(-1, 3)
    edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return int(np.count_nonzero(counts != 2))


def check_closed(model: Any) -> None:
    """InputError unless the model has triangles forming a closed surface."""
    corners = getattr(model, "corners", None)
    if corners is None:
        raise InputError(
            "effect self_shadowing needs the mesh's triangles (a model loaded from a mesh file)"
        )
    holes = open_edges(corners)
    if holes:
        raise InputError(
            f"effect self_shadowing needs a closed surface: mesh {model.name!r} has "
            f"{holes} edges not shared by two triangles (ray casting through the holes "
            "would see inside)"
        )


class _Masks:
    """Visibility masks per mesh (keyed by its corners' bytes), computed once."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._cache: dict[tuple[int, bytes], NDArray[np.uint8]] = {}

    def get(self, model: Any, threads: int = 0) -> NDArray[np.uint8]:
        import hashlib

        corners = getattr(model, "corners", None)
        if corners is None:
            check_closed(model)  # raises: no triangles
        key = (GRID_N, hashlib.sha256(np.ascontiguousarray(corners).tobytes()).digest())
        with self._lock:
            if key in self._cache:
                return self._cache[key]
        check_closed(model)  # once per mesh: the cached masks are of a closed one
        masks = _core.visibility_masks(
            np.ascontiguousarray(corners), np.ascontiguousarray(model.normals), GRID_N, threads
        )
        with self._lock:
            self._cache[key] = masks
        return masks


MASKS = _Masks()


def shadowed_reflection(
    model: Any, sun: NDArray[np.float64], observer: NDArray[np.float64], threads: int = 0
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The kernel's three outputs with self-shadowing (mesh-frame unit vectors,
    (N, 3) or (P, N, 3))."""
    masks = MASKS.get(model, threads)
    return _core.reflected_intensity(
        model.normals,
        model.areas,
        model.material_index,
        model.materials.parameters(),
        np.ascontiguousarray(sun),
        np.ascontiguousarray(observer),
        threads,
        False,
        masks,
        GRID_N,
    )


def _hook(reflection: object, ctx: object) -> object:
    from rsolc.pipeline import Reflection, StageContext

    assert isinstance(reflection, Reflection) and isinstance(ctx, StageContext)
    body = ctx.body
    if body is None:
        raise InputError("effect self_shadowing needs the mesh-frame directions")
    intensity, area, projected = shadowed_reflection(
        ctx.model, body.sun, body.observer, ctx.threads
    )
    return dataclasses.replace(
        reflection, intensity=intensity, material_area=area, projected_area=projected
    )


SELF_SHADOWING = register(
    Effect(
        name="self_shadowing",
        stage="reflectance",
        hook=_hook,
        parameters=(),
        applies=check_closed,
        doc=(
            "Facets shadowed from the Sun or hidden from the observer by other parts of a "
            "non-convex mesh: precomputed Embree visibility masks over a cube-map grid of "
            "directions, looked up with bilinear weights."
        ),
        signature=Signature(
            "deficits where a part of the body passes between a facet and the Sun "
            "or the observer: phase-dependent notches in glints",
            (("phase_angle_deg", "mean"), ("spin_phase_deg", "mean")),
        ),
        strengths=(),  # no free parameter
    )
)
