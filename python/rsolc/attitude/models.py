"""Attitude models: how observation-frame directions become mesh-frame ones.

The pipeline's attitude stage calls :meth:`AttitudeModel.to_body` once per
curve; the light-curve kernel only ever sees the mesh-frame directions it
returns, so a new attitude model (torque-free tumbling, say) plugs in here
without the kernel knowing how they were made.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from rsolc import _core
from rsolc.attitude.maneuvers import Maneuver

F64 = NDArray[np.float64]


@runtime_checkable
class AttitudeModel(Protocol):
    """What the pipeline needs from an attitude model."""

    def to_body(self, times_s: F64, sun: F64, observer: F64) -> tuple[F64, F64]:
        """Mesh-frame Sun and observer directions, each (T, 3), at ``times_s`` (T,)
        seconds since the curve starts, from observation-frame unit vectors (T, 3)."""
        ...


@dataclass(frozen=True)
class BodyFixed:
    """The directions are given in the mesh frame already (``rsolc.observe``)."""

    def to_body(self, times_s: F64, sun: F64, observer: F64) -> tuple[F64, F64]:
        """Return the directions unchanged."""
        return sun, observer


@dataclass(frozen=True, eq=False)
class FixedAxisAttitude:
    """A maneuver about a fixed axis (paper Eq. 4–6, Rodrigues rotation).

    Attributes
    ----------
    maneuver : Maneuver
        The rotation angle theta(t).
    axis : ndarray, shape (3,)
        Rotation axis k (observation frame).
    initial : ndarray, shape (3, 3)
        Initial orientation R0.
    """

    maneuver: Maneuver
    axis: F64
    initial: F64

    def to_body(self, times_s: F64, sun: F64, observer: F64) -> tuple[F64, F64]:
        """``(R_att(theta(t)) R0)^T v`` for the Sun and the observer directions."""
        _, angle = self.maneuver.rate_and_angle(times_s)
        axis = np.ascontiguousarray(self.axis, dtype=np.float64)
        initial = np.ascontiguousarray(self.initial, dtype=np.float64)
        return (
            _core.rotate_to_mesh_frame(axis, initial, angle, np.ascontiguousarray(sun)),
            _core.rotate_to_mesh_frame(axis, initial, angle, np.ascontiguousarray(observer)),
        )
