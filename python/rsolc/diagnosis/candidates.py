"""What the explain step tries (docs/physics.md §22): each registered effect
not in the baseline, each of the baseline's own uncertain parameters (the
site's zenith transmittance, r0 and sky brightness, each material's BRDF
scale), and about each located interval a Gaussian bump that is no physics."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from rsolc.errors import InputError
from rsolc.fit.curve import CurveProblem
from rsolc.parameters import Parameter
from rsolc.physics.registry import get_effect, known_effects

F64 = NDArray[np.float64]

#: Covariates that would point to each of the baseline's own parameters:
#: (covariate, "mean" or "variance"). An effect's come from its registered
#: signature (rsolc.physics.registry.Effect.evidence).
EVIDENCE: dict[str, tuple[tuple[str, str], ...]] = {
    "zenith_transmittance": (("airmass", "mean"),),
    "r0_zenith_m": (("airmass", "mean"),),
    "sky_brightness_mag_arcsec2": (("brightness", "variance"),),
    "brdf_scale": (("phase_angle_deg", "mean"), ("brightness", "mean")),
}
#: The site parameters tried, with their boxes (widened to hold the site's
#: value) and whether searched in log10.
SITE_PARAMETERS = (
    ("zenith_transmittance", 0.3, 0.99, False),
    ("r0_zenith_m", 0.01, 0.5, True),
    ("sky_brightness_mag_arcsec2", 15.0, 23.0, False),
)
#: Box of a material's BRDF scale.
BRDF_SCALE = (0.5, 2.0)
#: Bounds of the anomaly description: amplitude (share of the light), width (s).
ANOMALY_AMPLITUDE = (-0.6, 0.6)
ANOMALY_WIDTH_S = (0.5, 60.0)
#: Free parameters of an anomaly's description (amplitude, centre, width).
ANOMALY_PARAMETERS = 3
#: The anomaly's width default (inside its bounds; never a start).
ANOMALY_TYPICAL_WIDTH_S = 4.0


@dataclass(frozen=True)
class Candidate:
    """A way the model may be missing something: an effect, a parameter of the
    baseline that may be mis-set, or an anomaly (a bump named by nothing).

    Attributes
    ----------
    name : str
        The effect's name, ``site.<field>``, ``brdf_scale.<material>`` or
        ``anomaly.<i>``.
    kind : str
        "effect", "parameter" or "anomaly".
    parameters : tuple of Parameter
        Its free parameters (their boxes are the search's).
    apply : callable
        ``apply(problem, values)``: the problem with it (``values`` by parameter name).
    before : dict
        A parameter candidate's value in the baseline (by parameter name).
    evidence : tuple of (covariate, statistic)
        The covariates that would point to it.
    typical_start : bool
        Whether the parameters' defaults (an effect's typical values) are a
        start besides the grid.
    """

    name: str
    kind: str
    parameters: tuple[Parameter, ...]
    apply: Callable[[CurveProblem, dict[str, float]], CurveProblem]
    before: dict[str, float]
    evidence: tuple[tuple[str, str], ...]
    typical_start: bool = False


def _free(p: Parameter) -> bool:
    return p.free and p.upper > p.lower


def effect_candidate(name: str) -> Candidate:
    """A registered effect with its free parameters (log10 where they span two
    decades or more), the rest at their defaults."""
    effect = get_effect(name)
    parameters = tuple(
        replace(p, log=p.lower > 0 and p.upper / p.lower >= 100.0)
        for p in effect.parameters
        if _free(p)
    )
    fixed = {p.name: p.default for p in effect.parameters if not _free(p)}

    def apply(problem: CurveProblem, values: dict[str, float]) -> CurveProblem:
        setting = effect.setting(None, **fixed, **values)
        return replace(problem, effects=(*problem.effects, setting))

    return Candidate(name, "effect", parameters, apply, {}, effect.evidence, typical_start=True)


def site_candidate(field: str, lower: float, upper: float, log: bool, value: float) -> Candidate:
    """A site parameter, now ``value``, free within [lower, upper] (widened to hold it)."""

    def apply(problem: CurveProblem, values: dict[str, float]) -> CurveProblem:
        site = replace(problem.site, **{field: values[field]})  # type: ignore[arg-type]
        return replace(problem, site=site)

    p = Parameter(field, value, min(lower, value), max(upper, value), log=log)
    return Candidate(f"site.{field}", "parameter", (p,), apply, {field: value}, EVIDENCE[field])


def brdf_candidate(material: str) -> Candidate:
    """A material's BRDF scaled (its B, ρ_d and ρ_v alike)."""
    from rsolc.reflectance.materials import MaterialTable

    def apply(problem: CurveProblem, values: dict[str, float]) -> CurveProblem:
        s = values["scale"]
        table = problem.model.materials
        i = table.index(material)
        m = table.materials[i]
        scaled = replace(m, B=m.B * s, rho_d=m.rho_d * s, rho_v=m.rho_v * s)
        mats = (*table.materials[:i], scaled, *table.materials[i + 1 :])
        new = MaterialTable(table.names, mats, table.sources, table.aliases, table.default_material)
        return replace(problem, model=replace(problem.model, materials=new))

    p = Parameter("scale", 1.0, *BRDF_SCALE, log=True)
    return Candidate(
        f"brdf_scale.{material}", "parameter", (p,), apply, {"scale": 1.0}, EVIDENCE["brdf_scale"]
    )


def candidates(problem: CurveProblem) -> list[Candidate]:
    """Every candidate for a problem: each registered effect not already on (and
    able to act on its satellite), the site's zenith transmittance, r0 and sky
    brightness, and each material's BRDF scale when there are several
    materials (one scale is the gain)."""
    from rsolc.physics.registry import check_applicable

    out: list[Candidate] = []
    on = {e.name for e in problem.effects}
    for name in known_effects():
        if name in on:
            continue
        try:
            check_applicable([get_effect(name).setting()], problem.model)
        except InputError:
            continue
        out.append(effect_candidate(name))
    for field, lo, hi, log in SITE_PARAMETERS:
        out.append(site_candidate(field, lo, hi, log, float(getattr(problem.site, field))))
    used = np.unique(problem.model.material_index)
    if used.size > 1:
        out.extend(brdf_candidate(problem.model.materials.names[int(i)]) for i in used)
    return out


def anomaly_candidate(index: int, span: Sequence[float], time_s: F64) -> Candidate:
    """A Gaussian bump 1 + a exp(−½((t − c)/w)²) on the object's light about a
    located interval ``span`` ([start, end], s from the first sample): what a
    localised mismatch looks like, named by nothing."""
    t = np.asarray(time_s, dtype=np.float64) - float(time_s[0])
    a, b = span
    end = float(t[-1])
    pad = max(0.25 * (b - a), 2.0)
    c_lo, c_hi = max(0.0, a - pad), min(end, b + pad)
    parameters = (
        Parameter("amplitude", 0.0, *ANOMALY_AMPLITUDE),
        Parameter("centre_s", min(max(0.5 * (a + b), c_lo), c_hi), c_lo, c_hi, "s"),
        Parameter("width_s", ANOMALY_TYPICAL_WIDTH_S, *ANOMALY_WIDTH_S, "s", log=True),
    )

    def apply(problem: CurveProblem, values: dict[str, float]) -> CurveProblem:
        x = (t - values["centre_s"]) / values["width_s"]
        m = 1.0 + values["amplitude"] * np.exp(-0.5 * x * x)
        if problem.modulation is not None:
            m = m * problem.modulation
        return replace(problem, modulation=np.asarray(m))

    return Candidate(f"anomaly.{index}", "anomaly", parameters, apply, {}, ())
