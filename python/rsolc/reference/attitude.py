"""NumPy twin of the attitude maneuvers and Rodrigues rotation (Sect. 4.1, Eq. 4–6)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from rsolc.reference._common import (
    MANEUVER_KINDS,
    FloatArray,
    _vectors,
)


# --------------------------------------------------------------------------
# 3. Attitude (Sect. 4.1, Eq. 4-6).
# --------------------------------------------------------------------------
def _damped(
    t: FloatArray, omega0: float, half_life_s: float, period_s: float
) -> tuple[FloatArray, FloatArray]:
    """Eq. 4 rate and its closed-form integral."""
    a = math.log(2.0) / half_life_s
    b = 2.0 * math.pi / period_s
    decay = np.exp(-a * t)
    cos_bt = np.cos(b * t)
    sin_bt = np.sin(b * t)
    rate: FloatArray = omega0 * decay * cos_bt
    angle: FloatArray = omega0 * (decay * (b * sin_bt - a * cos_bt) + a) / (a * a + b * b)
    return rate, angle


def _constant(t: FloatArray, omega0: float, alpha: float) -> tuple[FloatArray, FloatArray]:
    """Eq. 5 rate (alpha > 0) and its integral; 0 after omega0 / alpha."""
    t_stop = omega0 / alpha
    spinning = t < t_stop
    rate: FloatArray = np.where(spinning, omega0 - alpha * t, 0.0)
    angle: FloatArray = np.where(
        spinning, omega0 * t - 0.5 * alpha * t * t, omega0 * omega0 / (2.0 * alpha)
    )
    return rate, angle


def _validate_maneuver(
    kind: str,
    omega0: float,
    half_life_s: float,
    period_s: float,
    alpha: float,
    duration_s: float,
) -> None:
    """Raise ValueError for an unknown kind or an out-of-range parameter."""
    if kind not in MANEUVER_KINDS:
        msg = f"unknown maneuver kind {kind!r}; expected one of {MANEUVER_KINDS}"
        raise ValueError(msg)
    # (name, value, strictly positive?)
    checks: list[tuple[str, float, bool]] = [("omega0", omega0, False)]
    if kind.endswith("_damped"):
        checks += [("half_life_s", half_life_s, True), ("period_s", period_s, True)]
    if kind.endswith("_constant"):
        checks.append(("alpha", alpha, False))
    if kind.startswith("accelerating"):
        checks.append(("duration_s", duration_s, False))
    for name, value, strict in checks:
        ok = math.isfinite(value) and (value > 0.0 if strict else value >= 0.0)
        if not ok:
            bound = "> 0" if strict else ">= 0"
            msg = f"{name} must be finite and {bound} for {kind}, got {value}"
            raise ValueError(msg)


def angular_rate_and_angle(
    kind: str,
    t: ArrayLike,
    omega0: float,
    half_life_s: float = 0.0,
    period_s: float = 0.0,
    alpha: float = 0.0,
    duration_s: float = 0.0,
) -> tuple[FloatArray, FloatArray]:
    """Angular rate omega(t) and rotation angle theta(t) of a maneuver.

    Parameters
    ----------
    kind : str
        One of :data:`MANEUVER_KINDS`.
    t : array_like, shape (T,)
        Times since the start of the curve, s.
    omega0 : float
        Initial (stabilizing) or final (accelerating) rate, rad/s, >= 0.
    half_life_s : float, optional
        Half-life gamma of the damped forms (Eq. 4), s, > 0.
    period_s : float, optional
        Oscillation period T of the damped forms (Eq. 4), s, > 0.
    alpha : float, optional
        Deceleration of the constant forms (Eq. 5), rad/s^2, >= 0; 0 means
        tumbling.
    duration_s : float, optional
        Curve length T_s over which the accelerating forms reverse the
        stabilizing ones in time, s, >= 0.

    Returns
    -------
    rate : ndarray, shape (T,)
        omega(t), rad/s.
    angle : ndarray, shape (T,)
        theta(t) = int_0^t omega dt', rad.

    Raises
    ------
    ValueError
        For an unknown kind, a non-positive half-life or period of a damped
        form, a negative or non-finite omega0, alpha or duration.

    Notes
    -----
    Accelerating forms are omega_a(t) = omega_s(T_s - t) and
    theta_a(t) = Theta_s(T_s) - Theta_s(T_s - t).
    """
    _validate_maneuver(kind, omega0, half_life_s, period_s, alpha, duration_s)
    tt = np.asarray(t, dtype=np.float64)
    if kind == "inactive":
        return np.zeros(tt.shape), np.zeros(tt.shape)
    if kind == "tumbling" or (kind.endswith("_constant") and alpha == 0.0):
        return np.full(tt.shape, float(omega0)), omega0 * tt
    damped = kind.endswith("_damped")

    def stabilizing(x: FloatArray) -> tuple[FloatArray, FloatArray]:
        if damped:
            return _damped(x, omega0, half_life_s, period_s)
        return _constant(x, omega0, alpha)

    if kind.startswith("stabilizing"):
        return stabilizing(tt)

    rate_rev, angle_rev = stabilizing(duration_s - tt)
    _, angle_end = stabilizing(np.array([duration_s]))
    angle: FloatArray = angle_end[0] - angle_rev
    return rate_rev, angle


def rodrigues(axis: ArrayLike, angle: ArrayLike) -> FloatArray:
    """Rotation matrices about a fixed axis (Eq. 6).

    Parameters
    ----------
    axis : array_like, shape (3,)
        Rotation axis (normalised here; must be non-zero).
    angle : array_like, shape (T,)
        Rotation angles theta, rad.

    Returns
    -------
    ndarray, shape (T, 3, 3)
        R = I + sin(theta) [k x] + (1 - cos(theta)) [k x]^2.
    """
    k = np.asarray(axis, dtype=np.float64)
    if k.shape != (3,):
        msg = f"axis must have shape (3,), got {k.shape}"
        raise ValueError(msg)
    norm = math.sqrt(float(k[0] * k[0] + k[1] * k[1] + k[2] * k[2]))
    if not (norm > 0.0 and math.isfinite(norm)):
        msg = "axis must be a finite non-zero vector"
        raise ValueError(msg)
    k = k / norm
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]], dtype=np.float64)
    cross2 = cross @ cross
    theta = np.asarray(angle, dtype=np.float64)[..., None, None]
    out: FloatArray = np.eye(3) + np.sin(theta) * cross + (1.0 - np.cos(theta)) * cross2
    return out


def rotate_to_mesh_frame(
    axis: ArrayLike, initial: ArrayLike, angle: ArrayLike, vectors: ArrayLike
) -> FloatArray:
    """Rotate observation-frame vectors into the mesh frame.

    Parameters
    ----------
    axis : array_like, shape (3,)
        Spin axis k (normalised here).
    initial : array_like, shape (3, 3)
        Initial orientation R0 (mesh frame to observation frame at t = 0).
    angle : array_like, shape (T,)
        Rotation angles theta(t), rad.
    vectors : array_like, shape (T, 3)
        Observation-frame vectors, one per angle.

    Returns
    -------
    ndarray, shape (T, 3)
        v_mesh = (R_att(theta) R0)^T v.
    """
    r0 = np.asarray(initial, dtype=np.float64)
    if r0.shape != (3, 3):
        msg = f"initial must have shape (3, 3), got {r0.shape}"
        raise ValueError(msg)
    v = _vectors(vectors, "vectors")
    total = rodrigues(axis, angle) @ r0
    out: FloatArray = np.einsum("...ji,...j->...i", total, v)
    return out
