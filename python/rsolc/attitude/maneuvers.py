"""Attitude maneuvers (paper Sect. 4.1, Eq. 4–6; docs/physics.md §3)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rsolc import _core
from rsolc.errors import InputError
from rsolc.vocabulary import CLASS_NAMES as CLASS_NAMES  # re-exported

#: Engine maneuver kinds and the class each belongs to.
KIND_CLASS: dict[str, str] = {
    "inactive": "inactive",
    "tumbling": "tumbling",
    "stabilizing_damped": "stabilizing",
    "stabilizing_constant": "stabilizing",
    "accelerating_damped": "accelerating",
    "accelerating_constant": "accelerating",
}


#: Bounds of a maneuver's parameters: finite and far beyond any real spin
#: (3600 deg/s = 10 turns a second); the engine checks each form's own needs.
_PARAMETER_BOUNDS: dict[str, tuple[float, float]] = {
    "omega0_deg_s": (-3600.0, 3600.0),
    "half_life_s": (0.0, 1e9),
    "period_s": (0.0, 1e9),
    "alpha_deg_s2": (-1e6, 1e6),
    "duration_s": (0.0, 1e6),
}


def _in_range(value: object, lo: float, hi: float) -> bool:
    """Whether ``value`` is a real number (not a bool) in [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        return False
    try:
        number = float(value)
    except OverflowError:
        return False
    return math.isfinite(number) and lo <= number <= hi


@dataclass(frozen=True)
class Maneuver:
    """One attitude maneuver about a fixed axis.

    Rates are in degrees at this edge; the engine gets radians.
    """

    kind: str
    omega0_deg_s: float = 0.0
    half_life_s: float = 0.0
    period_s: float = 0.0
    alpha_deg_s2: float = 0.0
    duration_s: float = 120.0

    def __post_init__(self) -> None:
        if not isinstance(self.kind, str) or self.kind not in KIND_CLASS:
            known = ", ".join(KIND_CLASS)
            raise InputError(f"unknown maneuver kind {self.kind!r}; expected one of {known}")
        for name, (lo, hi) in _PARAMETER_BOUNDS.items():
            value = getattr(self, name)
            if not _in_range(value, lo, hi):
                raise InputError(
                    f"maneuver {self.kind}: {name} = {value!r}: expected a finite number "
                    f"in [{lo:g}, {hi:g}]"
                )
        if self.duration_s <= 0.0:
            raise InputError(
                f"maneuver {self.kind}: duration_s must be > 0, got {self.duration_s!r}"
            )

    @property
    def label(self) -> str:
        """The class this maneuver belongs to (one of CLASS_NAMES)."""
        return KIND_CLASS[self.kind]

    def rate_and_angle(self, t_s: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Angular rate (rad/s) and rotation angle (rad) at times ``t_s``."""
        t = np.ascontiguousarray(t_s, dtype=np.float64).reshape(-1)
        try:
            rate, angle = _core.maneuver_rate_angle(
                self.kind,
                t,
                math.radians(self.omega0_deg_s),
                self.half_life_s,
                self.period_s,
                math.radians(self.alpha_deg_s2),
                self.duration_s,
            )
        except _core.InvalidArgument as exc:
            raise InputError(f"maneuver {self.kind}: {exc}") from None
        return rate, angle


def to_mesh_frame(
    maneuver: Maneuver,
    axis: ArrayLike,
    initial: ArrayLike,
    t_s: ArrayLike,
    vectors: ArrayLike,
) -> NDArray[np.float64]:
    """Express observation-frame vectors in the mesh frame at each time.

    Parameters
    ----------
    maneuver : Maneuver
    axis : array_like, shape (3,)
        Rotation axis k (normalised here).
    initial : array_like, shape (3, 3)
        Initial orientation R0 (a rotation matrix).
    t_s : array_like, shape (T,)
        Times since the start of the curve, s.
    vectors : array_like, shape (T, 3)
        Unit vectors (Sun or observer direction) in the observation frame.

    Returns
    -------
    ndarray, shape (T, 3)
        ``(R_att(theta(t)) R0)^T v`` for each sample.
    """
    _, angle = maneuver.rate_and_angle(t_s)
    return _core.rotate_to_mesh_frame(
        np.ascontiguousarray(axis, dtype=np.float64),
        np.ascontiguousarray(initial, dtype=np.float64),
        angle,
        np.ascontiguousarray(vectors, dtype=np.float64),
    )


def random_rotation(rng: np.random.Generator) -> NDArray[np.float64]:
    """A rotation matrix uniform on SO(3) (from a uniform unit quaternion)."""
    q = rng.standard_normal(4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def random_axis(rng: np.random.Generator) -> NDArray[np.float64]:
    """A unit vector uniform on the sphere."""
    v = rng.standard_normal(3)
    return np.asarray(v / np.linalg.norm(v), dtype=np.float64)
