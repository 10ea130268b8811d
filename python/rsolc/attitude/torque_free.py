"""Torque-free rotation of a rigid body with any inertia tensor (non-principal-axis
rotation, "NPA tumbling"), in closed form (docs/physics.md §18).

Euler's equations I ω̇ = (I ω) × ω conserve |H| = |I ω| and 2T = ω · I ω.
With principal moments I1 < I2 < I3 and the dynamic inertia D = H²/2T, the
body rates are Jacobi elliptic functions (Landau & Lifshitz, *Mechanics*,
§37): for D > I2 (short-axis mode, about the axis of largest moment)

    ω1 = A1 cn τ,  ω2 = s A2 sn τ,  ω3 = s A3 dn τ,
    A1² = (2T I3 − H²)/(I1 (I3 − I1)),  A2² = (2T I3 − H²)/(I2 (I3 − I2)),
    A3² = (H² − 2T I1)/(I3 (I3 − I1)),
    τ = λ (t + t0),  λ² = (I3 − I2)(H² − 2T I1)/(I1 I2 I3),
    k² = (I2 − I1)(2T I3 − H²)/((I3 − I2)(H² − 2T I1)),

s the sign of ω3; for D < I2 (long-axis mode) the roles of axes 1 and 3
swap. The body-rate period is P = 4 K(k)/λ. The orientation follows from
the angular momentum, fixed in space: with Euler angles (ψ, θ, φ) about an
inertial z along H, cos θ = I3 ω3/H, tan φ = I1 ω1/(I2 ω2), and the
precession ψ̇ = H (I1 ω1² + I2 ω2²)/(I1² ω1² + I2² ω2²), integrated by
Gauss–Legendre between samples (in the long-axis mode the frame is
relabelled cyclically so that its third axis is the one of least moment).
Rotation about a principal axis, and a spherical tensor, are steady
rotations about a fixed axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ellipj, ellipk, ellipkinc

from rsolc.errors import InputError

F64 = NDArray[np.float64]

#: Relative spread of the moments below which the tensor is spherical.
SPHERICAL = 1e-12
#: Gauss–Legendre nodes per sample interval for the precession angle.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(6)


def principal_axes(inertia: ArrayLike) -> tuple[F64, F64]:
    """Moments in increasing order and the right-handed axes (columns) they belong to."""
    j = np.asarray(inertia, dtype=np.float64)
    if j.shape != (3, 3) or not np.all(np.isfinite(j)):
        raise InputError(f"an inertia tensor must be a finite 3 x 3 matrix, got shape {j.shape}")
    j = 0.5 * (j + j.T)
    moments, axes = np.linalg.eigh(j)
    if moments[0] <= 0 or moments[2] > moments[0] + moments[1] * (1 + 1e-9):
        raise InputError(
            f"not a physical inertia tensor: principal moments {moments.tolist()} "
            "(each must be positive and at most the sum of the other two)"
        )
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1.0
    return moments, axes


def _rot_z(a: F64) -> F64:
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack(
        [np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2
    )


def _rot_x(a: F64) -> F64:
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack(
        [np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2
    )


@dataclass(frozen=True)
class _Modes:
    """Closed-form rates in a (possibly relabelled) principal frame whose third axis
    carries the dn-term's partner (see the module docstring)."""

    moments: F64  # (3,) in the relabelled order
    amplitude: F64  # (3,)
    sign: float
    rate: float  # lambda
    m: float  # k^2
    tau0: float
    short_axis: bool


def _modes(moments: F64, omega0: F64) -> _Modes:
    i1, i2, i3 = moments
    h2 = float(np.sum((moments * omega0) ** 2))
    t2 = float(np.sum(moments * omega0**2))
    short = bool(h2 > t2 * i2)
    # An axisymmetric tensor has one mode only (D cannot pass the double moment);
    # rounding must not pick the other.
    if short and i3 - i2 <= SPHERICAL * i3:
        short = False
    elif not short and i2 - i1 <= SPHERICAL * i3:
        short = True
    if short:
        a = np.sqrt(
            np.maximum(
                [
                    (t2 * i3 - h2) / (i1 * (i3 - i1)),
                    (t2 * i3 - h2) / (i2 * (i3 - i2)),
                    (h2 - t2 * i1) / (i3 * (i3 - i1)),
                ],
                0.0,
            )
        )
        rate = math.sqrt(max((i3 - i2) * (h2 - t2 * i1) / (i1 * i2 * i3), 0.0))
        m = (i2 - i1) * (t2 * i3 - h2) / ((i3 - i2) * (h2 - t2 * i1))
        sign = 1.0 if omega0[2] >= 0 else -1.0
        cn0, sn0 = (
            omega0[0] / a[0] if a[0] > 0 else 1.0,
            sign * omega0[1] / a[1] if a[1] > 0 else 0.0,
        )
    else:
        a = np.sqrt(
            np.maximum(
                [
                    (t2 * i3 - h2) / (i1 * (i3 - i1)),
                    (h2 - t2 * i1) / (i2 * (i2 - i1)),
                    (h2 - t2 * i1) / (i3 * (i3 - i1)),
                ],
                0.0,
            )
        )
        rate = math.sqrt(max((i2 - i1) * (t2 * i3 - h2) / (i1 * i2 * i3), 0.0))
        m = (i3 - i2) * (h2 - t2 * i1) / ((i2 - i1) * (t2 * i3 - h2))
        sign = 1.0 if omega0[0] >= 0 else -1.0
        cn0, sn0 = (
            omega0[2] / a[2] if a[2] > 0 else 1.0,
            sign * omega0[1] / a[1] if a[1] > 0 else 0.0,
        )
    m = min(max(m, 0.0), 1.0 - 1e-15)
    phase = math.atan2(sn0, cn0)
    # F(phase | m) for any phase: whole half-turns add 2K each.
    turns = math.floor(phase / math.pi + 0.5)
    tau0 = float(ellipkinc(phase - turns * math.pi, m)) + turns * 2.0 * float(ellipk(m))
    return _Modes(moments, a, sign, rate, m, tau0 / rate if rate > 0 else 0.0, short)


def body_rates(moments: ArrayLike, omega0: ArrayLike, t_s: ArrayLike) -> F64:
    """Principal-frame body rates ω(t), (T, 3), for principal moments I1 < I2 < I3 and
    the initial rates ω(0) in that frame (closed form)."""
    mom = np.asarray(moments, dtype=np.float64)
    w0 = np.asarray(omega0, dtype=np.float64)
    t = np.asarray(t_s, dtype=np.float64)
    md = _modes(mom, w0)
    sn, cn, dn, _ = ellipj(md.rate * (t + md.tau0), md.m)
    a, s = md.amplitude, md.sign
    if md.short_axis:
        return np.stack([a[0] * cn, s * a[1] * sn, s * a[2] * dn], axis=-1)
    return np.stack([s * a[0] * dn, s * a[1] * sn, a[2] * cn], axis=-1)


def body_rate_period(moments: ArrayLike, omega0: ArrayLike) -> float:
    """P = 4 K(k)/λ, the period of the body rates (inf for a steady rotation)."""
    md = _modes(np.asarray(moments, dtype=np.float64), np.asarray(omega0, dtype=np.float64))
    return 4.0 * float(ellipk(md.m)) / md.rate if md.rate > 0 else math.inf


def _cyclic(short_axis: bool) -> NDArray[np.intp]:
    # Long-axis mode: relabel (1, 2, 3) -> (2, 3, 1) so the third axis is the
    # one of least moment (right-handed, cyclic).
    return np.array([0, 1, 2] if short_axis else [1, 2, 0])


def _euler(mom: F64, w: F64, h: float) -> tuple[F64, F64]:
    """θ and φ of the frame (axes in order, third the precession reference)."""
    hb = mom * w / h
    theta = np.arccos(np.clip(hb[..., 2], -1.0, 1.0))
    phi = np.arctan2(hb[..., 0], hb[..., 1])
    return theta, phi


def _psi_rate(mom: F64, w: F64, h: float) -> F64:
    num = mom[0] * w[..., 0] ** 2 + mom[1] * w[..., 1] ** 2
    den = (mom[0] * w[..., 0]) ** 2 + (mom[1] * w[..., 1]) ** 2
    return np.asarray(h * num / den)


@dataclass(frozen=True, eq=False)
class TorqueFreeAttitude:
    """An attitude model (rsolc.attitude.models.AttitudeModel): torque-free rotation.

    Attributes
    ----------
    inertia : ndarray (3, 3)
        Inertia tensor in the mesh frame (any units: only ratios matter).
    omega0 : ndarray (3,)
        Angular velocity at t = 0 in the observation frame, rad/s.
    initial : ndarray (3, 3)
        Orientation at t = 0: v_obs = initial @ v_mesh (as FixedAxisAttitude's R0).
    """

    inertia: F64
    omega0: F64
    initial: F64

    def rotation(self, times_s: ArrayLike) -> F64:
        """Mesh-to-observation rotations (T, 3, 3) at ``times_s``."""
        t = np.asarray(times_s, dtype=np.float64)
        moments, axes = principal_axes(self.inertia)
        start = np.asarray(self.initial, dtype=np.float64) @ axes  # principal -> obs at t = 0
        w_obs = np.asarray(self.omega0, dtype=np.float64)
        w_p = start.T @ w_obs
        h_vec = moments * w_p
        h = float(np.linalg.norm(h_vec))
        spread = (moments[2] - moments[0]) / moments[2]
        if h == 0.0:
            return np.broadcast_to(np.asarray(self.initial, dtype=np.float64), (t.size, 3, 3))
        # Steady rotation: spherical tensor, or spin about a principal axis.
        if spread < SPHERICAL or np.linalg.norm(np.cross(h_vec, w_p)) <= 1e-12 * h * np.linalg.norm(
            w_p
        ):
            from rsolc import _core

            speed = float(np.linalg.norm(w_obs))
            axis = w_obs / speed
            turn = np.stack([_core.rodrigues(axis, np.asarray([speed * x]))[0] for x in t])
            return np.asarray(turn @ np.asarray(self.initial, dtype=np.float64))
        md = _modes(moments, w_p)
        order = _cyclic(md.short_axis)
        frame = start[:, order]
        mom = moments[order]
        rates = body_rates(moments, w_p, t)[:, order]
        theta, phi = _euler(mom, rates, h)
        # psi(t) = integral of psi' from 0: Gauss-Legendre on each interval.
        edges = np.concatenate([[0.0], t])
        lo, hi = edges[:-1], edges[1:]
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        nodes = mid[:, None] + half[:, None] * _GL_X[None, :]
        w_nodes = body_rates(moments, w_p, nodes.ravel())[:, order]
        dpsi = (_psi_rate(mom, w_nodes, h).reshape(nodes.shape) @ _GL_W) * half
        psi = np.cumsum(dpsi)
        theta0, phi0 = _euler(mom, (w_p[order])[None, :], h)
        fixed = frame @ (_rot_x(theta0) @ _rot_z(phi0))[0].T  # inertial (H-aligned) -> obs
        body = _rot_z(psi) @ _rot_x(theta) @ _rot_z(phi)  # frame -> inertial
        # mesh -> obs = fixed @ body @ (mesh -> frame); mesh -> frame = (axes[:, order])^T.
        return np.asarray(fixed[None] @ body @ axes[:, order].T[None])

    def to_body(self, times_s: F64, sun: F64, observer: F64) -> tuple[F64, F64]:
        """Mesh-frame Sun and observer directions: R(t)^T v."""
        rot = self.rotation(times_s)
        return (
            np.ascontiguousarray(np.einsum("tji,tj->ti", rot, sun)),
            np.ascontiguousarray(np.einsum("tji,tj->ti", rot, observer)),
        )


def shell_inertia(normals: ArrayLike, areas: ArrayLike, centroids: ArrayLike) -> F64:
    """Inertia tensor (per unit areal density) of the mesh as a uniform thin shell,
    about its area centroid: each facet a disc of its area at its centroid, in its
    plane (exact as facets shrink)."""
    n = np.asarray(normals, dtype=np.float64)
    a = np.asarray(areas, dtype=np.float64)
    c = np.asarray(centroids, dtype=np.float64)
    centre = (a[:, None] * c).sum(axis=0) / a.sum()
    r = c - centre
    # Second moment S = sum A (r r^T + A/(4 pi) (1 - n n^T)); J = tr(S) 1 - S.
    s = (
        np.einsum("f,fi,fj->ij", a, r, r)
        + np.einsum("f,ij->ij", a * a / (4.0 * math.pi), np.eye(3))
        - np.einsum("f,fi,fj->ij", a * a / (4.0 * math.pi), n, n)
    )
    return np.asarray(np.trace(s) * np.eye(3) - s)
