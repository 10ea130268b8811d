"""Fit the simulation to one recorded light curve: attitude inversion (issue 12).

The model is the pipeline's expected counts (rsolc.pipeline.expected_curves)
for the recording's own geometry; the likelihood is Gaussian with the
engine's own noise model at the model (Eq. 26 variance, digitisation's 1/12
DN² included), gaps (NaN counts) skipped:

    −2 ln L = Σ_t [(c_t − g μ_t)² / V_t(g) + ln V_t(g)],
    V_t(g) = g² (2^b / N_well)² σ²_t + 1/12,  μ_t in DN,

with g a photometric gain. Free parameters: the initial orientation R0 (a
rotation vector), the rotation axis (cos of its polar angle and its azimuth),
the maneuver form's own parameters and g (profiled: for each trial attitude
the g that minimises the weighted squares is used, then refined with the
rest). The search: PySwarms' global-best swarm over the box, the whole swarm
evaluated in one batched pipeline call, then PRAXIS from the swarm's best;
several independent swarms (docs/physics.md §20).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.attitude.maneuvers import KIND_CLASS, Maneuver
from rsolc.attitude.models import FixedAxisAttitude
from rsolc.errors import InputError
from rsolc.fit.refine import RefineSettings, praxis_seed
from rsolc.fit.swarm import SwarmSettings, run_swarm
from rsolc.physics.registry import EffectSetting
from rsolc.pipeline import Geometry, expected_curves
from rsolc.radiometry.profiles import Site, Telescope
from rsolc.reflectance.satellite import SatelliteModel

F64 = NDArray[np.float64]

#: Fewest valid samples a fit accepts.
MIN_SAMPLES = 50
#: Gain searched within [1/GAIN_SPAN, GAIN_SPAN] (profiled in between).
GAIN_SPAN = 1.5


@dataclass(frozen=True)
class Form:
    """One maneuver form and the box of its own parameters.

    ``names`` are Maneuver fields except ``t_stop_s`` (the constant forms'
    deceleration is α = ω0 / t_stop); ``log`` marks parameters searched in log10.
    """

    kind: str
    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    log: tuple[bool, ...]

    def maneuver(self, values: Sequence[float], duration_s: float) -> Maneuver:
        """The Maneuver of these parameter values."""
        p = dict(zip(self.names, (float(v) for v in values), strict=True))
        if "t_stop_s" in p:
            t_stop = p.pop("t_stop_s")
            p["alpha_deg_s2"] = p["omega0_deg_s"] / t_stop
        return Maneuver(self.kind, duration_s=duration_s, **p)


#: The forms of each class (bounds: the dataset's ranges, docs/physics.md §10, widened).
FORMS: dict[str, tuple[Form, ...]] = {
    "inactive": (Form("inactive", (), (), (), ()),),
    "tumbling": (Form("tumbling", ("omega0_deg_s",), (0.0,), (40.0,), (False,)),),
    "stabilizing": (
        Form(
            "stabilizing_damped",
            ("omega0_deg_s", "half_life_s", "period_s"),
            (0.0, 1.0, 1.0),
            (40.0, 240.0, 120.0),
            (False, True, True),
        ),
        Form(
            "stabilizing_constant",
            ("omega0_deg_s", "t_stop_s"),
            (0.0, 10.0),
            (40.0, 480.0),
            (False, True),
        ),
    ),
    "accelerating": (
        Form(
            "accelerating_damped",
            ("omega0_deg_s", "half_life_s", "period_s"),
            (0.0, 1.0, 1.0),
            (40.0, 240.0, 120.0),
            (False, True, True),
        ),
        Form(
            "accelerating_constant",
            ("omega0_deg_s", "t_stop_s"),
            (0.0, 10.0),
            (40.0, 480.0),
            (False, True),
        ),
    ),
}

#: Attitude parameters common to every form: rotation vector of R0 (3), the
#: axis's cos(polar angle) and azimuth (2).
ATTITUDE_NAMES = ("r0_x", "r0_y", "r0_z", "axis_cos_theta", "axis_phi")
_ATT_LO = np.array([-math.pi, -math.pi, -math.pi, -1.0, -math.pi])
_ATT_HI = np.array([math.pi, math.pi, math.pi, 1.0, math.pi])


def rotation_matrix(rotvec: F64) -> F64:
    """Rotation matrix of a rotation vector (Rodrigues)."""
    v = np.asarray(rotvec, dtype=np.float64)
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return np.eye(3)
    k = v / angle
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.asarray(np.eye(3) + math.sin(angle) * kx + (1.0 - math.cos(angle)) * (kx @ kx))


def axis_vector(cos_theta: float, phi: float) -> F64:
    """The unit axis of polar-angle cosine and azimuth."""
    s = math.sqrt(max(0.0, 1.0 - cos_theta * cos_theta))
    return np.array([s * math.cos(phi), s * math.sin(phi), cos_theta])


@dataclass(frozen=True)
class CurveData:
    """A recording reduced to what the fit needs: counts (NaN in gaps) at times."""

    time_s: F64
    counts: F64

    @property
    def valid(self) -> NDArray[np.bool_]:
        """Samples that hold a count."""
        return np.isfinite(self.counts)


@dataclass(frozen=True)
class CurveProblem:
    """The model of one recording: satellite, instrument, geometry (C = 1), effects."""

    model: SatelliteModel
    telescope: Telescope
    site: Site
    geometry: Geometry
    data: CurveData
    effects: tuple[EffectSetting, ...] = ()
    threads: int = 0

    def __post_init__(self) -> None:
        n = int(np.count_nonzero(self.data.valid))
        if n < MIN_SAMPLES:
            raise InputError(f"the recording has {n} valid samples; a fit needs {MIN_SAMPLES}")

    @property
    def dn_per_electron(self) -> float:
        """Eq. 27's gain, DN per electron."""
        return float(2.0**self.telescope.adc_bits / self.telescope.full_well_e)

    def expected(self, maneuvers: Sequence[Maneuver], axes: F64, initials: F64) -> tuple[F64, F64]:
        """Expected counts μ (DN) and their variance (DN², digitisation included) of P
        attitudes at unit gain, each (P, T): one batched pipeline call."""
        p = len(maneuvers)
        g = self.geometry
        rows = {
            f: (np.broadcast_to(v, (p, *v.shape[1:])) if isinstance(v, np.ndarray) else v)
            for f in Geometry.__dataclass_fields__
            if f != "times_s"
            for v in [getattr(g, f)]
        }
        batch = Geometry(times_s=g.times_s, **{k: v for k, v in rows.items()})
        attitudes = [FixedAxisAttitude(m, axes[i], initials[i]) for i, m in enumerate(maneuvers)]
        _, _, _, signal = expected_curves(
            self.model,
            self.telescope,
            self.site,
            batch,
            attitudes,
            effects=self.effects,
            threads=self.threads,
        )
        k = self.dn_per_electron
        return signal.mean * k, signal.variance * k * k + 1.0 / 12.0


def profiled_gain(counts: F64, mu: F64, var: F64) -> F64:
    """Per row, the gain minimising Σ (c − g μ)² / V over valid samples (V at g = 1),
    clipped to [1/GAIN_SPAN, GAIN_SPAN]."""
    w = 1.0 / var
    num = np.nansum(w * counts * mu, axis=-1)
    den = np.nansum(w * mu * mu, axis=-1)
    g = np.divide(num, den, out=np.ones_like(num), where=den > 0)
    return np.asarray(np.clip(g, 1.0 / GAIN_SPAN, GAIN_SPAN))


def neg2_log_likelihood(counts: F64, mu: F64, var: F64, gain: F64) -> tuple[F64, F64]:
    """(−2 ln L, χ²) per row at the given gains, gaps skipped."""
    g = np.asarray(gain, dtype=np.float64)[..., None]
    model = g * mu
    v = g * g * (var - 1.0 / 12.0) + 1.0 / 12.0
    r2 = (counts - model) ** 2 / v
    valid = np.isfinite(counts)
    chi2 = np.where(valid, r2, 0.0).sum(axis=-1)
    return chi2 + np.where(valid, np.log(v), 0.0).sum(axis=-1), chi2


@dataclass
class FitResult:
    """The best fit of one form."""

    form: Form
    x: F64  # attitude (5) + form parameters + [log10 gain]
    neg2_log_l: float
    chi2: float
    n_samples: int
    n_parameters: int
    evaluations: int
    optima: list[tuple[float, F64]] = field(default_factory=list)

    @property
    def bic(self) -> float:
        """k ln N − 2 ln L."""
        return float(self.n_parameters * math.log(self.n_samples) + self.neg2_log_l)

    @property
    def chi2_dof(self) -> float:
        """χ² per degree of freedom."""
        return float(self.chi2 / max(self.n_samples - self.n_parameters, 1))


def _unpack(form: Form, u: F64) -> tuple[F64, F64, list[float]]:
    """Search vector → (R0, axis, form parameter values)."""
    r0 = rotation_matrix(u[:3])
    axis = axis_vector(float(u[3]), float(u[4]))
    own = u[5 : 5 + len(form.names)]
    values = [10.0**v if lg else v for v, lg in zip(own, form.log, strict=True)]
    return r0, axis, values


def _box(form: Form) -> tuple[F64, F64]:
    lo = [np.log10(v) if lg else v for v, lg in zip(form.lower, form.log, strict=True)]
    hi = [np.log10(v) if lg else v for v, lg in zip(form.upper, form.log, strict=True)]
    return np.concatenate([_ATT_LO, lo]), np.concatenate([_ATT_HI, hi])


def _costs(problem: CurveProblem, form: Form, us: F64, gains: F64 | None) -> F64:
    """−2 ln L of each search vector (rows); ``gains`` None: profiled."""
    duration = float(problem.data.time_s[-1] - problem.data.time_s[0]) + 1e-9
    mans, axes, initials = [], [], []
    for u in us:
        r0, axis, values = _unpack(form, u)
        mans.append(form.maneuver(values, max(duration, 1.0)))
        axes.append(axis)
        initials.append(r0)
    mu, var = problem.expected(mans, np.array(axes), np.array(initials))
    c = problem.data.counts[None, :]
    g = profiled_gain(c, mu, var) if gains is None else gains
    neg2, _ = neg2_log_likelihood(c, mu, var, g)
    return np.asarray(np.where(np.isfinite(neg2), neg2, np.inf))


def fit_form(
    problem: CurveProblem,
    form: Form,
    *,
    seed: int = 0,
    swarms: int = 3,
    swarm: SwarmSettings | None = None,
    refine: RefineSettings | None = None,
) -> FitResult:
    """The best fit of one maneuver form: ``swarms`` independent swarms, each
    refined by PRAXIS (attitude, form parameters and log10 gain together)."""
    from rsolc import _core

    settings = swarm or SwarmSettings(particles=40, iterations=60)
    ref = refine or RefineSettings(max_evaluations=3000, xtol_rel=1e-8, ftol_rel=1e-12)
    lo, hi = _box(form)
    optima: list[tuple[float, F64]] = []
    evaluations = 0
    for run in range(swarms):

        def objective(us: F64) -> F64:
            return _costs(problem, form, np.asarray(us), None)

        _, best = run_swarm(
            objective, lo, hi, settings, seed=seed, run=run, stream=f"curve-{form.kind}"
        )
        evaluations += settings.particles * settings.iterations
        mu, var = _model_at(problem, form, best)
        g0 = float(profiled_gain(problem.data.counts[None, :], mu, var)[0])
        x0 = np.concatenate([best, [math.log10(g0)]])
        lo_g = np.concatenate([lo, [-math.log10(GAIN_SPAN)]])
        hi_g = np.concatenate([hi, [math.log10(GAIN_SPAN)]])

        def one(x: F64) -> float:
            return float(_costs(problem, form, x[None, :-1], np.array([10.0 ** x[-1]]))[0])

        if ref.enabled:
            r = _core.refine_praxis(
                one,
                np.clip(x0, lo_g, hi_g),
                lo_g,
                hi_g,
                ref.xtol_rel,
                ref.ftol_rel,
                ref.max_evaluations,
                praxis_seed(seed, run, f"curve-{form.kind}-praxis"),
            )
            x, value = np.asarray(r["x"]), float(r["value"])
            evaluations += int(r["evaluations"])
        else:
            x, value = x0, one(x0)
        optima.append((value, x))
    optima.sort(key=lambda o: o[0])
    value, x = optima[0]
    mu, var = _model_at(problem, form, x[:-1])
    _, chi2 = neg2_log_likelihood(problem.data.counts[None, :], mu, var, np.array([10.0 ** x[-1]]))
    n = int(np.count_nonzero(problem.data.valid))
    return FitResult(
        form=form,
        x=x,
        neg2_log_l=value,
        chi2=float(chi2[0]),
        n_samples=n,
        n_parameters=x.size,
        evaluations=evaluations,
        optima=optima,
    )


def _model_at(problem: CurveProblem, form: Form, u: F64) -> tuple[F64, F64]:
    duration = float(problem.data.time_s[-1] - problem.data.time_s[0]) + 1e-9
    r0, axis, values = _unpack(form, u)
    return problem.expected(
        [form.maneuver(values, max(duration, 1.0))], axis[None, :], r0[None, :, :]
    )


def curvature_uncertainties(problem: CurveProblem, result: FitResult) -> dict[str, float]:
    """1σ of each search parameter from the curvature of −2 ln L at the optimum:
    covariance = 2 H⁻¹, H by central differences (all stencil points in one
    batched evaluation). NaN where the curvature is not positive definite (a
    degenerate direction, e.g. the axis of a body spinning about it)."""
    form = result.form
    x = result.x
    d = x.size
    lo, hi = _box(form)
    span = np.concatenate([hi - lo, [2.0 * math.log10(GAIN_SPAN)]])
    h = 1e-3 * span
    points = [x]
    for i in range(d):
        for sign in (1.0, -1.0):
            e = x.copy()
            e[i] += sign * h[i]
            points.append(e)
    pairs = [(i, j) for i in range(d) for j in range(i + 1, d)]
    for i, j in pairs:
        for si, sj in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
            e = x.copy()
            e[i] += si * h[i]
            e[j] += sj * h[j]
            points.append(e)
    pts = np.array(points)
    f = _costs(problem, form, pts[:, :-1], 10.0 ** pts[:, -1])
    f0 = f[0]
    hess = np.empty((d, d))
    for i in range(d):
        hess[i, i] = (f[1 + 2 * i] + f[2 + 2 * i] - 2.0 * f0) / h[i] ** 2
    base = 1 + 2 * d
    for k, (i, j) in enumerate(pairs):
        pp, pm, mp, mm = f[base + 4 * k : base + 4 * k + 4]
        hess[i, j] = hess[j, i] = (pp - pm - mp + mm) / (4.0 * h[i] * h[j])
    names = [*ATTITUDE_NAMES, *form.names, "log10_gain"]
    try:
        cov = 2.0 * np.linalg.inv(hess)
        sigma = np.sqrt(np.where(np.diag(cov) > 0, np.diag(cov), np.nan))
        if (
            not np.all(np.isfinite(np.linalg.eigvalsh(hess)))
            or np.min(np.linalg.eigvalsh(hess)) <= 0
        ):
            sigma = np.where(np.diag(hess) > 0, sigma, np.nan)
    except np.linalg.LinAlgError:
        sigma = np.full(d, np.nan)
    out = {}
    for name, value, s_i, lg in zip(
        names, x, sigma, (False,) * 5 + form.log + (True,), strict=True
    ):
        if lg:  # searched in log10: the parameter's own 1 sigma
            key = name.removeprefix("log10_")
            out[key] = float(10.0**value * math.log(10.0) * s_i)
        else:
            out[name] = float(s_i)
    return out


def describe(result: FitResult, duration_s: float) -> dict[str, Any]:
    """The fit as JSON-ready values (the keys of docs/formats.md, "fit-curve JSON")."""
    form = result.form
    r0, axis, values = _unpack(form, result.x[:-1])
    maneuver = form.maneuver(values, duration_s)
    return {
        "class": maneuver.label,
        "maneuver": {
            "kind": maneuver.kind,
            "omega0_deg_s": maneuver.omega0_deg_s,
            "half_life_s": maneuver.half_life_s,
            "period_s": maneuver.period_s,
            "alpha_deg_s2": maneuver.alpha_deg_s2,
            "duration_s": maneuver.duration_s,
        },
        "axis": axis.tolist(),
        "initial_orientation": r0.tolist(),
        "gain": float(10.0 ** result.x[-1]),
        "chi2_dof": result.chi2_dof,
        "n_samples": result.n_samples,
        "bic": result.bic,
    }


def fit_curve(
    problem: CurveProblem,
    classes: Sequence[str],
    *,
    seed: int = 0,
    swarms: int = 3,
    swarm: SwarmSettings | None = None,
    refine: RefineSettings | None = None,
) -> dict[str, Any]:
    """Fit every form of the classes named and rank by BIC; alternatives within
    ΔBIC 2 of the best are listed."""
    t0 = time.perf_counter()
    unknown = [c for c in classes if c not in FORMS]
    if unknown:
        raise InputError(
            f"unknown maneuver class {unknown[0]!r}; expected one of {', '.join(FORMS)}"
        )
    results = [
        fit_form(problem, form, seed=seed, swarms=swarms, swarm=swarm, refine=refine)
        for c in classes
        for form in FORMS[c]
    ]
    results.sort(key=lambda r: r.bic)
    duration = float(problem.data.time_s[-1] - problem.data.time_s[0])
    best = results[0]
    out = describe(best, max(duration, 1.0))
    out["uncertainties"] = {
        k: (v if math.isfinite(v) else None)
        for k, v in curvature_uncertainties(problem, best).items()
    }
    per_class: dict[str, float] = {}
    for r in results:
        label = KIND_CLASS[r.form.kind]
        per_class[label] = min(per_class.get(label, math.inf), r.bic)
    out["bic"] = per_class
    out["alternatives"] = [
        {**describe(r, max(duration, 1.0)), "delta_bic": r.bic - best.bic}
        for r in results[1:]
        if r.bic - best.bic <= 2.0
    ]
    out["effects"] = [e.as_dict() for e in problem.effects]
    out["elapsed_s"] = time.perf_counter() - t0
    return out


# --------------------------------------------------------------------------- from a recording


#: A TLE further than this from the recording draws a warning.
TLE_WARN_DAYS = 30.0


def _embedded_file(meta: Any, key: str, directory: Any, suffix: str) -> str | None:
    """The path of a profile the metadata carries: its file if it still exists with
    the recorded checksum, else its embedded text written to ``directory``."""
    import hashlib
    from pathlib import Path

    entry = meta.get(key) if isinstance(meta, dict) else None
    if not isinstance(entry, dict):
        return None
    path = entry.get("path")
    digest = entry.get("sha256")
    if (
        isinstance(path, str)
        and Path(path).is_file()
        and isinstance(digest, str)
        and hashlib.sha256(Path(path).read_bytes()).hexdigest() == digest
    ):
        return path
    lines = entry.get("toml")
    if isinstance(lines, list) and all(isinstance(x, str) for x in lines):
        target = Path(directory) / f"{key}{suffix}"
        target.write_text("\n".join(lines) + "\n", encoding="utf-8")
        return str(target)
    if isinstance(path, str) and Path(path).is_file():
        return path
    return None


def _recording_tles(
    meta: dict[str, Any], tle: str | None, norad: int | None, tmp: Any
) -> list[Any]:
    from pathlib import Path

    from rsolc.geometry.tle import read_tles, select_object

    if tle is not None:
        return select_object(read_tles(tle), norad)
    entry = meta.get("tle")
    if isinstance(entry, dict) and isinstance(entry.get("line1"), str):
        path = Path(tmp) / "recording.tle"
        path.write_text(f"{entry['line1']}\n{entry['line2']}\n", encoding="ascii")
        return read_tles(path)
    raise InputError("no TLE: pass --tle, or use an ECSV written by rsolc")


def problem_from_recording(
    recording: Any,
    *,
    tle: str | None = None,
    norad: int | None = None,
    site: str | None = None,
    telescope: str | None = None,
    mesh: str | None = None,
    materials: str | None = None,
    effects: Sequence[EffectSetting] = (),
    threads: int = 0,
    warn: Any = None,
) -> CurveProblem:
    """The fit problem of a recording (rsolc.dataset.recording.Recording): its
    geometry from the TLE and site (the metadata's, or those given, which win)
    at its own UTC sample times, its satellite and telescope.

    Raises
    ------
    InputError
        What the geometry needs is missing (one line naming each), fewer than
        MIN_SAMPLES valid samples, or the satellite is not above the site.
    """
    import tempfile

    from rsolc.dataset.block import pass_geometry
    from rsolc.geometry.track import track_fields
    from rsolc.paths import DEFAULT_MATERIALS, DEFAULT_MESH, DEFAULT_TELESCOPE, data_path
    from rsolc.radiometry.profiles import load_site, load_telescope
    from rsolc.reflectance.materials import load_material_table
    from rsolc.reflectance.satellite import load_satellite
    from rsolc.vocabulary import GEOMETRY_SERIES

    meta = recording.meta if isinstance(recording.meta, dict) else {}
    t0 = meta.get("t0_unix")
    missing = []
    if not isinstance(t0, (int, float)) or not math.isfinite(t0):
        missing.append("UTC times (a t_utc column or t0_unix in the metadata)")
    with tempfile.TemporaryDirectory() as tmp:
        site_path = site or _embedded_file(meta, "site", tmp, ".toml")
        if site_path is None:
            missing.append("a site: pass --site")
        tles = None
        try:
            tles = _recording_tles(meta, tle, norad, tmp)
        except InputError as exc:
            if "no TLE" not in str(exc):
                raise
            missing.append("no TLE: pass --tle, or use an ECSV written by rsolc")
        if missing:
            raise InputError("cannot compute the recording's geometry: " + "; ".join(missing))
        assert site_path is not None and tles is not None and isinstance(t0, (int, float))
        tel_path = (
            telescope
            or _embedded_file(meta, "telescope", tmp, ".toml")
            or str(data_path(DEFAULT_TELESCOPE))
        )
        mat_path = (
            materials
            or _embedded_file(meta, "materials", tmp, ".toml")
            or str(data_path(DEFAULT_MATERIALS))
        )
        mesh_path = (
            mesh or _embedded_file(meta, "mesh", tmp, ".obj") or str(data_path(DEFAULT_MESH))
        )
        site_profile = load_site(site_path)
        tel = load_telescope(tel_path)
        model = load_satellite(mesh_path, load_material_table(mat_path))
    t_unix = float(t0) + np.asarray(recording.time_s, dtype=np.float64)
    epochs = np.array([t.epoch_unix for t in tles])
    days = float(np.min(np.abs(epochs - float(np.mean(t_unix))))) / 86400.0
    if days > TLE_WARN_DAYS and warn is not None:
        warn(f"the nearest TLE epoch is {days:.1f} days from the recording")
    fields = track_fields(tles, site_profile, t_unix)
    geo = {k: fields[k][None] for k in (*GEOMETRY_SERIES, "sun_distance_km")}
    geometry = pass_geometry(
        np.asarray(recording.time_s, dtype=np.float64),
        fields["sun"][None],
        fields["observer"][None],
        fields["position_km"][None],
        geo,
    )
    data = CurveData(np.asarray(recording.time_s, dtype=np.float64), np.asarray(recording.counts))
    return CurveProblem(model, tel, site_profile, geometry, data, tuple(effects), threads)
