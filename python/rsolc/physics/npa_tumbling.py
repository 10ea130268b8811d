"""``npa_tumbling``: torque-free rotation with the mesh's inertia tensor (attitude stage).

The paper's tumbling turns the body at a constant rate about one fixed axis,
which only a spherical inertia tensor (or a spin about a principal axis)
does. A real tumbling body under no torque keeps its angular momentum H and
energy while its angular velocity wanders through the body: non-principal-
axis rotation, two frequencies in the light curve (Pravec et al. 2005). With
this effect each *tumbling* curve starts with the same orientation R0 and
angular velocity ω0 k as the paper's and then rotates torque-free
(rsolc.attitude.torque_free, closed form with Jacobi elliptic functions);
stabilizing, accelerating and inactive curves, which the paper's classes
drive by torques, are left as they are.

Inertia: the mesh as a uniform thin shell (rsolc.attitude.torque_free.
shell_inertia: spacecraft are shells of panels more than solid blocks), its
second and third principal moments multiplied by ``scale_y`` and ``scale_z``
(default 1: the mesh's own) so a fit can adjust the ratios; a tensor given
directly goes through the Python API (TorqueFreeAttitude). docs/physics.md §18.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from rsolc.attitude.models import FixedAxisAttitude
from rsolc.attitude.torque_free import TorqueFreeAttitude, principal_axes, shell_inertia
from rsolc.errors import InputError
from rsolc.physics.registry import Effect, Parameter, Signature, Strength, register

F64 = NDArray[np.float64]


def mesh_inertia(model: object, scale_y: float = 1.0, scale_z: float = 1.0) -> F64:
    """The mesh's shell inertia tensor (mesh frame) with its 2nd and 3rd principal
    moments scaled."""
    base = shell_inertia(
        model.normals,  # type: ignore[attr-defined]
        model.areas,  # type: ignore[attr-defined]
        model.centroids,  # type: ignore[attr-defined]
    )
    moments, axes = principal_axes(base)
    scaled = moments * np.array([1.0, scale_y, scale_z])
    tensor = axes @ np.diag(scaled) @ axes.T
    principal_axes(tensor)  # refuses a tensor no body can have
    return np.asarray(tensor)


def _hook(body: object, ctx: object) -> object:
    from rsolc.pipeline import BodyDirections, StageContext

    assert isinstance(body, BodyDirections) and isinstance(ctx, StageContext)
    try:
        inertia = mesh_inertia(ctx.model, ctx.params["scale_y"], ctx.params["scale_z"])
    except InputError as exc:
        raise InputError(f"effect npa_tumbling: {exc}") from None
    sun, obs = body.sun.copy(), body.observer.copy()
    geometry = ctx.geometry
    for c, att in enumerate(ctx.attitudes):
        if not isinstance(att, FixedAxisAttitude):
            raise InputError(
                "effect npa_tumbling needs each curve's maneuver and initial orientation "
                "(simulated curves have them; rsolc.observe's mesh-frame directions do not)"
            )
        if att.maneuver.kind != "tumbling":
            continue
        omega = np.radians(att.maneuver.omega0_deg_s) * np.asarray(att.axis, dtype=np.float64)
        torque_free = TorqueFreeAttitude(inertia, omega, np.asarray(att.initial))
        sun[c], obs[c] = torque_free.to_body(
            geometry.times_s, geometry.sun[c], geometry.observer[c]
        )
    return dataclasses.replace(body, sun=sun, observer=obs)


NPA_TUMBLING = register(
    Effect(
        name="npa_tumbling",
        stage="attitude",
        hook=_hook,
        parameters=(
            Parameter(
                "scale_y",
                default=1.0,
                lower=0.5,
                upper=2.0,
                unit="",
                free=True,
                doc="factor on the mesh's intermediate principal moment",
            ),
            Parameter(
                "scale_z",
                default=1.0,
                lower=0.5,
                upper=2.0,
                unit="",
                free=True,
                doc="factor on the mesh's largest principal moment",
            ),
        ),
        doc=(
            "Tumbling curves rotate torque-free with the mesh's (shell) inertia tensor "
            "instead of about one fixed axis: non-principal-axis rotation, closed form."
        ),
        signature=Signature(
            "a second frequency and a slow beat in tumbling curves; residuals grow "
            "along the curve as the fixed-axis model drifts out of phase",
            (("time_s", "mean"), ("spin_phase_deg", "mean")),
        ),
        strengths=(
            Strength("scale_y", 0.8, 1.25, "mass-model uncertainty of a CubeSat"),
            Strength("scale_z", 0.8, 1.25, "mass-model uncertainty of a CubeSat"),
        ),
    )
)
