"""Simple baseline BRDF models (ABg and Phong) to compare Beard–Maxwell fits against.

A Beard–Maxwell fit has eight parameters; these baselines have three or four.
Fitting them to the same scan shows whether the extra parameters buy a real
improvement.

Geometry follows :mod:`rsolc.reflectance.measurements`: the surface normal is +z and both
the sun direction ``s`` and the observer direction ``o`` point away from the
surface, ``s = (sin θi cos φi, sin θi sin φi, cos θi)``. The specular
direction of ``s`` is therefore ``r = (-s_x, -s_y, s_z)``, i.e. θr = θi and
φr = φi + 180°.

Models (ρ in sr^-1; every model is zero where ``s_z <= 0`` or ``o_z <= 0``):

ABg (Harvey–Shack form used by stray-light codes such as Zemax and FRED),
plus a Lambertian term::

    ρ = ρ_d + A / (B + x^g),   x = |β - β0|

where ``β = (o_x, o_y)`` is the projection of the scattered direction on the
surface plane and ``β0 = (-s_x, -s_y) = (sin θi cos(φi+180°), sin θi sin(φi+180°))``
that of the specular direction, so ``x = |(o_x + s_x, o_y + s_y)|`` and the
peak ``ρ_d + A/B`` sits at the specular direction.

Phong, energy-normalised (Lewis 1994; Lafortune & Willems 1994)::

    ρ = ρ_d + ρ_s (m + 2) / (2π) cos^m α,   cos α = max(0, o · r)

Here ``ρ_d`` is the diffuse BRDF *value* (sr^-1), not an albedo: the
directional-hemispherical reflectance of the diffuse term is ``π ρ_d``.

Fits use :func:`scipy.optimize.least_squares` in a well-scaled
parameterisation (log10 of the positive parameters), from a small fixed grid
of starting points, keeping the best; nothing is random. Residuals are
``sqrt(w) (ρ_model - ρ_meas)`` (``space="linear"``) or
``sqrt(w) (ln max(ρ_model, 1e-12) - ln max(ρ_meas, 1e-12))`` (``space="log"``).
SciPy is imported only when a fit is run; the models and :func:`fit_metrics`
need NumPy alone.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.reflectance.measurements import BrdfMeasurements

__all__ = [
    "ABG_PARAMS",
    "LOG_FLOOR",
    "PHONG_PARAMS",
    "BaselineFit",
    "abg",
    "evaluate_fit",
    "fit_abg",
    "fit_metrics",
    "fit_phong",
    "phong",
]

F64 = NDArray[np.float64]
Params = Mapping[str, float] | Sequence[float] | F64

#: Floor applied to model and measured values before taking logarithms.
LOG_FLOOR = 1e-12
#: Parameter names, in the order the positional form of ``params`` uses.
ABG_PARAMS = ("A", "B", "g", "rho_d")
PHONG_PARAMS = ("rho_d", "rho_s", "m")

# Bounds of the fitted (internal) parameters.
# ABg: log10 A, log10 B, g, log10 ρ_d.   Phong: log10 ρ_d, log10 ρ_s, log10 m.
_ABG_LO = np.array([-15.0, -15.0, 0.0, -12.0])
_ABG_HI = np.array([10.0, 3.0, 4.0, 4.0])
_PHONG_LO = np.array([-12.0, -12.0, -3.0])
_PHONG_HI = np.array([4.0, 4.0, 6.0])
# Starting grids (deterministic).
_ABG_G0 = (0.5, 1.0, 2.0, 3.0)
_ABG_LOG_B0 = (-8.0, -5.0, -2.0, 0.0)
_PHONG_LOG_M0 = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
_SPACES = ("log", "linear")


@dataclass(frozen=True)
class BaselineFit:
    """Result of one baseline fit.

    Attributes
    ----------
    model : str
        ``"abg"`` or ``"phong"``.
    params : dict of str to float
        Fitted parameters: ``A, B, g, rho_d`` (ABg) or ``rho_d, rho_s, m``
        (Phong); ``A``, ``rho_d`` and ``rho_s`` in sr^-1.
    space : str
        ``"log"`` or ``"linear"``: where the residuals were minimised.
    rmse_linear, rmse_log, median_relative_error : float
        The metrics of :func:`fit_metrics` for the fitted model.
    n_measurements : int
        Number of measurement rows fitted.
    """

    model: str
    params: dict[str, float] = field(hash=False)
    space: str
    rmse_linear: float
    rmse_log: float
    median_relative_error: float
    n_measurements: int


def _as_vector(params: Params, names: tuple[str, ...]) -> tuple[float, ...]:
    if isinstance(params, Mapping):
        missing = [n for n in names if n not in params]
        if missing:
            raise ValueError(f"missing parameter(s) {', '.join(missing)}; expected {names}")
        return tuple(float(params[n]) for n in names)
    values = tuple(float(v) for v in np.asarray(params, dtype=np.float64).ravel())
    if len(values) != len(names):
        raise ValueError(f"expected {len(names)} parameters {names}, got {len(values)}")
    return values


def _directions(sun: F64, observer: F64) -> tuple[F64, F64]:
    s = np.asarray(sun, dtype=np.float64)
    o = np.asarray(observer, dtype=np.float64)
    if s.ndim != 2 or s.shape[1] != 3 or s.shape != o.shape:
        raise ValueError(
            f"sun and observer must both have shape (N, 3); got {s.shape} and {o.shape}"
        )
    return s, o


def abg(params: Params, sun: F64, observer: F64) -> F64:
    """Evaluate the ABg + Lambertian BRDF.

    Parameters
    ----------
    params : mapping or sequence of float
        ``{"A", "B", "g", "rho_d"}`` or the values in that order.
    sun, observer : ndarray, shape (N, 3)
        Unit vectors from the surface to the sun and to the observer.

    Returns
    -------
    ndarray, shape (N,)
        ``ρ_d + A / (B + x^g)`` in sr^-1, with ``x = |(o_x + s_x, o_y + s_y)|``
        the projected distance from the specular direction; zero where either
        direction is at or below the horizon.
    """
    a, b, g, rho_d = _as_vector(params, ABG_PARAMS)
    s, o = _directions(sun, observer)
    x = np.hypot(o[:, 0] + s[:, 0], o[:, 1] + s[:, 1])
    value = rho_d + a / (b + np.power(x, g))
    visible = (s[:, 2] > 0.0) & (o[:, 2] > 0.0)
    return np.where(visible, value, 0.0)


def phong(params: Params, sun: F64, observer: F64) -> F64:
    """Evaluate the energy-normalised Phong BRDF.

    Parameters
    ----------
    params : mapping or sequence of float
        ``{"rho_d", "rho_s", "m"}`` or the values in that order.
    sun, observer : ndarray, shape (N, 3)
        Unit vectors from the surface to the sun and to the observer.

    Returns
    -------
    ndarray, shape (N,)
        ``ρ_d + ρ_s (m + 2) / (2π) cos^m α`` in sr^-1, ``cos α = max(0, o · r)``
        with ``r = (-s_x, -s_y, s_z)`` the mirror direction of the sun; zero
        where either direction is at or below the horizon.
    """
    rho_d, rho_s, m = _as_vector(params, PHONG_PARAMS)
    s, o = _directions(sun, observer)
    cos_alpha = np.clip(-o[:, 0] * s[:, 0] - o[:, 1] * s[:, 1] + o[:, 2] * s[:, 2], 0.0, 1.0)
    positive = cos_alpha > 0.0
    # cos^m α as exp(m ln cos α), without log(0) warnings; 0^m = 0 for m > 0.
    lobe = np.where(positive, np.exp(m * np.log(np.where(positive, cos_alpha, 1.0))), 0.0)
    if m == 0.0:
        lobe = np.ones_like(cos_alpha)
    value = rho_d + rho_s * (m + 2.0) / (2.0 * math.pi) * lobe
    visible = (s[:, 2] > 0.0) & (o[:, 2] > 0.0)
    return np.where(visible, value, 0.0)


def fit_metrics(model_values: F64, meas: BrdfMeasurements) -> dict[str, float]:
    """Goodness-of-fit metrics of model values against measurements.

    Parameters
    ----------
    model_values : ndarray, shape (N,)
        Model BRDF at the measurement geometries (sr^-1).
    meas : BrdfMeasurements
        The measurements; ``meas.weight`` weights the two RMS errors.

    Returns
    -------
    dict of str to float
        ``rmse_linear = sqrt(Σ w (ρ_model - ρ_meas)² / Σ w)``;
        ``rmse_log = sqrt(Σ w (ln max(ρ_model, 1e-12) - ln max(ρ_meas, 1e-12))² / Σ w)``;
        ``median_relative_error``: the median, over rows with ``ρ_meas > 0``,
        of ``|ρ_model - ρ_meas| / ρ_meas`` (unweighted; NaN if there are no
        such rows). The RMS errors are NaN if ``Σ w = 0``.
    """
    model = np.asarray(model_values, dtype=np.float64)
    measured = np.asarray(meas.brdf, dtype=np.float64)
    w = np.asarray(meas.weight, dtype=np.float64)
    if model.shape != measured.shape:
        raise ValueError(
            f"model_values has shape {model.shape}, measurements have {measured.shape}"
        )
    w_sum = float(np.sum(w))
    log_diff = np.log(np.maximum(model, LOG_FLOOR)) - np.log(np.maximum(measured, LOG_FLOOR))
    if w_sum > 0.0:
        rmse_linear = math.sqrt(float(np.sum(w * (model - measured) ** 2)) / w_sum)
        rmse_log = math.sqrt(float(np.sum(w * log_diff**2)) / w_sum)
    else:
        rmse_linear = rmse_log = math.nan
    positive = measured > 0.0
    if np.any(positive):
        rel = np.abs(model[positive] - measured[positive]) / measured[positive]
        median_rel = float(np.median(rel))
    else:
        median_rel = math.nan
    return {
        "rmse_linear": rmse_linear,
        "rmse_log": rmse_log,
        "median_relative_error": median_rel,
    }


def evaluate_fit(fit: BaselineFit, sun: F64, observer: F64) -> F64:
    """Evaluate a fitted baseline at new geometries.

    Parameters
    ----------
    fit : BaselineFit
        A result of :func:`fit_abg` or :func:`fit_phong`.
    sun, observer : ndarray, shape (N, 3)
        Unit vectors from the surface to the sun and to the observer.

    Returns
    -------
    ndarray, shape (N,)
        The model BRDF (sr^-1).
    """
    models: dict[str, Callable[[Params, F64, F64], F64]] = {"abg": abg, "phong": phong}
    try:
        model = models[fit.model]
    except KeyError:
        raise ValueError(f"unknown baseline model {fit.model!r}") from None
    return model(fit.params, sun, observer)


def _abg_from_internal(p: F64) -> tuple[float, ...]:
    return (10.0 ** p[0], 10.0 ** p[1], float(p[2]), 10.0 ** p[3])


def _phong_from_internal(p: F64) -> tuple[float, ...]:
    return (10.0 ** p[0], 10.0 ** p[1], 10.0 ** p[2])


def _check(meas: BrdfMeasurements, space: str) -> None:
    if space not in _SPACES:
        raise ValueError(f"space must be 'log' or 'linear', got {space!r}")
    if len(meas) == 0:
        raise ValueError("no measurements to fit")


def _clip_start(p: F64, lo: F64, hi: F64) -> F64:
    # Strictly inside the bounds, as least_squares requires.
    span = 1e-9 * (hi - lo)
    return np.clip(p, lo + span, hi - span)


def _fit(
    name: str,
    model: Callable[[Params, F64, F64], F64],
    to_params: Callable[[F64], tuple[float, ...]],
    names: tuple[str, ...],
    starts: list[F64],
    lo: F64,
    hi: F64,
    meas: BrdfMeasurements,
    space: str,
) -> BaselineFit:
    from scipy.optimize import least_squares  # type: ignore[import-untyped, unused-ignore]

    s, o = meas.directions()
    sqrt_w = np.sqrt(np.asarray(meas.weight, dtype=np.float64))
    measured = np.asarray(meas.brdf, dtype=np.float64)
    log_measured = np.log(np.maximum(measured, LOG_FLOOR))

    def residual(p: F64) -> F64:
        values = model(to_params(p), s, o)
        if space == "log":
            log_values: F64 = np.log(np.maximum(values, LOG_FLOOR))
            return sqrt_w * (log_values - log_measured)
        return sqrt_w * (values - measured)

    best_x: F64 | None = None
    best_cost = math.inf
    for start in starts:
        result: Any = least_squares(
            residual,
            _clip_start(start, lo, hi),
            bounds=(lo, hi),
            method="trf",
            x_scale="jac",
            ftol=1e-12,
            xtol=1e-12,
            gtol=1e-12,
            max_nfev=400,
        )
        cost = float(result.cost)
        if math.isfinite(cost) and cost < best_cost:
            best_cost, best_x = cost, np.asarray(result.x, dtype=np.float64)
    if best_x is None:
        raise ValueError(f"{name} fit failed from every starting point")
    values = to_params(best_x)
    metrics = fit_metrics(model(values, s, o), meas)
    return BaselineFit(
        model=name,
        params={n: float(v) for n, v in zip(names, values, strict=True)},
        space=space,
        rmse_linear=metrics["rmse_linear"],
        rmse_log=metrics["rmse_log"],
        median_relative_error=metrics["median_relative_error"],
        n_measurements=len(meas),
    )


def _level_guesses(meas: BrdfMeasurements) -> tuple[float, float]:
    """Floor (for ρ_d) and peak (for the lobe) of the measured values."""
    positive = meas.brdf[meas.brdf > 0.0]
    if positive.size == 0:
        return 1e-6, 1e-3
    floor = float(np.percentile(positive, 10.0))
    peak = float(np.max(positive))
    return max(floor, 1e-10), max(peak - floor, 1e-10)


def fit_abg(meas: BrdfMeasurements, space: str = "log") -> BaselineFit:
    """Fit the ABg + Lambertian model to measurements.

    Parameters
    ----------
    meas : BrdfMeasurements
        The measurements (weights are used).
    space : {"log", "linear"}
        Minimise residuals of ln ρ (every decade counts) or of ρ (the
        specular peak dominates).

    Returns
    -------
    BaselineFit
        ``model="abg"``, parameters ``A, B, g, rho_d`` and the metrics of
        :func:`fit_metrics`.

    Notes
    -----
    Internally fits ``log10 A ∈ [-15, 10]``, ``log10 B ∈ [-15, 3]``,
    ``g ∈ [0, 4]``, ``log10 ρ_d ∈ [-12, 4]`` from a 4 × 4 grid of starts over
    ``g`` and ``B`` (with ``A`` chosen so that ``A / B`` matches the measured
    peak), keeping the lowest cost. A fitted ``rho_d`` near 1e-12 means no
    diffuse term.
    """
    _check(meas, space)
    floor, peak = _level_guesses(meas)
    starts = [
        np.array([log_b + math.log10(peak), log_b, g, math.log10(floor)])
        for g in _ABG_G0
        for log_b in _ABG_LOG_B0
    ]
    return _fit("abg", abg, _abg_from_internal, ABG_PARAMS, starts, _ABG_LO, _ABG_HI, meas, space)


def fit_phong(meas: BrdfMeasurements, space: str = "log") -> BaselineFit:
    """Fit the energy-normalised Phong model to measurements.

    Parameters
    ----------
    meas : BrdfMeasurements
        The measurements (weights are used).
    space : {"log", "linear"}
        Minimise residuals of ln ρ or of ρ.

    Returns
    -------
    BaselineFit
        ``model="phong"``, parameters ``rho_d, rho_s, m`` and the metrics of
        :func:`fit_metrics`.

    Notes
    -----
    Internally fits ``log10 ρ_d ∈ [-12, 4]``, ``log10 ρ_s ∈ [-12, 4]``,
    ``log10 m ∈ [-3, 6]`` from starts at ``m = 1, 10, …, 1e6`` (with ``ρ_s``
    chosen so that the lobe's peak matches the measured peak), keeping the
    lowest cost. ``m`` up to 1e6 covers mirror-like peaks.
    """
    _check(meas, space)
    floor, peak = _level_guesses(meas)
    starts = []
    for log_m in _PHONG_LOG_M0:
        rho_s = peak * 2.0 * math.pi / (10.0**log_m + 2.0)
        starts.append(np.array([math.log10(floor), math.log10(rho_s), log_m]))
    return _fit(
        "phong",
        phong,
        _phong_from_internal,
        PHONG_PARAMS,
        starts,
        _PHONG_LO,
        _PHONG_HI,
        meas,
        space,
    )
