"""Labelled datasets (`rsolc.dataset.draws`, `rsolc.dataset.jobs`): draws, layout,
reproducibility across workers and dask, resumption, ECSV export, realism.

One small pass catalogue (the shipped CryoSat-2 TLEs over the shipped site,
a few months of 2015) is computed once per session into pytest's temporary
directory; nothing touches ~/.cache.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest

import rsolc
from rsolc.attitude.maneuvers import CLASS_NAMES, KIND_CLASS, Maneuver, random_axis, random_rotation
from rsolc.dataset import block as block_module
from rsolc.dataset import draws as simulate
from rsolc.dataset import jobs as ds
from rsolc.dataset.block import count_magnitude_peaks, simulate_block
from rsolc.dataset.draws import (
    SERIES,
    ManeuverRanges,
    SimulationConfig,
    draw_maneuver,
    stratified_split,
)
from rsolc.dataset.jobs import JobInputs, prepare_job, simulate_dataset
from rsolc.dataset.store import export_curve, read_dataset
from rsolc.errors import InputError
from rsolc.geometry.catalog import PassCatalog
from rsolc.geometry.tle import read_tles, tle_checksum
from rsolc.radiometry.profiles import Site, Telescope, load_site, load_telescope
from rsolc.recordings import read_recording
from rsolc.reflectance.materials import load_material_table
from rsolc.reflectance.satellite import SatelliteModel, load_satellite
from rsolc.rng import generator

# Searched spans, shortest first: the first with enough passes is used.
SPANS = (
    ("2015-09-01T00:00:00Z", "2015-12-01T00:00:00Z"),
    ("2015-06-01T00:00:00Z", "2016-06-01T00:00:00Z"),
)
MIN_PASSES = 5
N = 40  # curves of the reference dataset: 10 per class
SEED = 7
SHARD = 10


def pass_durations(catalog: PassCatalog) -> np.ndarray:
    t = [catalog.pass_arrays(i)["t_unix"] for i in range(catalog.n_passes)]
    return np.array([float(x[-1] - x[0]) if len(x) > 1 else 0.0 for x in t])


def find_job(cache: Path) -> JobInputs:
    """Inputs over the first span with >= MIN_PASSES passes of >= 120 s."""
    for start, end in SPANS:
        job = prepare_job(start=start, end=end, cache_dir=str(cache))
        if (pass_durations(PassCatalog.load(job.passes)) >= 120.0).sum() >= MIN_PASSES:
            return job
    pytest.fail(f"no span in {SPANS} has {MIN_PASSES} passes of 120 s")


@dataclasses.dataclass(frozen=True)
class Engine:
    catalog: PassCatalog
    model: SatelliteModel
    telescope: Telescope
    site: Site


@pytest.fixture(scope="session")
def job(tmp_path_factory: pytest.TempPathFactory) -> JobInputs:
    # A fixed folder under the session's base temp, shared with test_cli_simulate.
    cache = tmp_path_factory.getbasetemp() / "rsolc-pass-cache"
    cache.mkdir(exist_ok=True)
    return find_job(cache)


@pytest.fixture(scope="session")
def engine(job: JobInputs) -> Engine:
    return Engine(
        PassCatalog.load(job.passes),
        load_satellite(job.mesh, load_material_table(job.materials)),
        load_telescope(job.telescope),
        load_site(job.site),
    )


@pytest.fixture(scope="session")
def ref_path(job: JobInputs, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ref") / "ref.h5"
    simulate_dataset(SimulationConfig(n_curves=N, seed=SEED), job, out, shard_size=SHARD)
    return out


@pytest.fixture(scope="session")
def ref(ref_path: Path) -> dict[str, Any]:
    return read_dataset(ref_path)


def array_keys(data: dict[str, Any]) -> list[str]:
    return sorted(k for k, v in data.items() if isinstance(v, np.ndarray))


def assert_same_curves(a: dict[str, Any], b: dict[str, Any]) -> None:
    """Every per-curve array identical (counts, labels, split, meta, series)."""
    assert array_keys(a) == array_keys(b)
    for k in array_keys(a):
        assert a[k].dtype == b[k].dtype, k
        assert np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f"), k


# --------------------------------------------------------------------------- configuration


def test_config_defaults_follow_the_paper() -> None:
    cfg = SimulationConfig(n_curves=7500)
    assert cfg.duration_s == 120.0 and cfg.rate_hz == 10.0 and cfg.n_samples == 1200
    assert cfg.test_fraction == 0.2
    assert cfg.classes == CLASS_NAMES == ("accelerating", "inactive", "stabilizing", "tumbling")
    r = cfg.ranges
    assert (r.omega0_max_deg_s, r.half_life_max_s, r.period_max_s) == (30.0, 120.0, 60.0)
    assert 0.0 < r.t_stop_min_s <= r.t_stop_max_s
    assert SimulationConfig.from_json(cfg.to_json()) == cfg
    odd = SimulationConfig(
        n_curves=3,
        seed=9,
        duration_s=60.0,
        rate_hz=2.0,
        ranges=ManeuverRanges(omega0_max_deg_s=5.0),
        classes=("tumbling",),
    )
    assert SimulationConfig.from_json(odd.to_json()) == odd


@pytest.mark.parametrize(
    ("kw", "needle"),
    [
        ({"n_curves": 0}, "at least 1"),
        ({"n_curves": -5}, "at least 1"),
        ({"n_curves": 4, "classes": ("inactive", "spinning")}, "'spinning'"),
        ({"n_curves": 4, "classes": ()}, "class"),
        ({"n_curves": 4, "duration_s": 0.0}, "duration"),
        ({"n_curves": 4, "test_fraction": 1.0}, "test_fraction"),
    ],
)
def test_config_rejects_bad_values(kw: dict[str, Any], needle: str) -> None:
    with pytest.raises(InputError, match=needle):
        SimulationConfig(**kw)


# --------------------------------------------------------------------------- draws


def test_maneuver_draws_stay_in_the_paper_ranges() -> None:
    # The paper's ranges as printed: no minimum rotation (that is tested below).
    cfg = SimulationConfig(n_curves=1, ranges=ManeuverRanges(min_rotation_deg=0.0))
    draws = {
        label: [draw_maneuver(label, generator(3, i, "curve"), cfg) for i in range(2000)]
        for label in CLASS_NAMES
    }
    for label, ms in draws.items():
        assert {m.label for m in ms} == {label}
        assert all(m.duration_s == 120.0 for m in ms)
    assert all(m.omega0_deg_s == 0.0 and m.kind == "inactive" for m in draws["inactive"])
    for label in ("tumbling", "stabilizing", "accelerating"):
        w = np.array([m.omega0_deg_s for m in draws[label]])
        assert w.min() >= 0.0 and w.max() <= 30.0
        assert w.min() < 1.0 and w.max() > 29.0  # uniform over the whole range
    assert all(m.half_life_s == m.period_s == m.alpha_deg_s2 == 0.0 for m in draws["tumbling"])
    for label in ("stabilizing", "accelerating"):
        damped = [m for m in draws[label] if m.kind.endswith("_damped")]
        const = [m for m in draws[label] if m.kind.endswith("_constant")]
        assert len(damped) + len(const) == 2000
        assert 0.43 < len(damped) / 2000 < 0.57  # half and half (3.1 sigma)
        gamma = np.array([m.half_life_s for m in damped])
        period = np.array([m.period_s for m in damped])
        assert gamma.min() > 0.0 and gamma.max() <= 120.0 and gamma.max() > 115.0
        assert period.min() > 0.0 and period.max() <= 60.0 and period.max() > 57.0
        assert all(m.alpha_deg_s2 == 0.0 for m in damped)
        # alpha = omega0 / t_stop with t_stop uniform in [30, 240] s (docs/physics.md §10).
        alpha = np.array([m.alpha_deg_s2 for m in const])
        omega0 = np.array([m.omega0_deg_s for m in const])
        assert alpha.min() >= 0.0 and alpha.max() <= 30.0 / 30.0
        t_stop = omega0[alpha > 0] / alpha[alpha > 0]
        assert t_stop.min() >= 30.0 - 1e-9 and t_stop.max() <= 240.0 + 1e-9
        assert t_stop.min() < 40.0 and t_stop.max() > 230.0
        assert all(m.half_life_s == m.period_s == 0.0 for m in const)


def test_rotating_draws_turn_at_least_the_minimum() -> None:
    cfg = SimulationConfig(n_curves=1)
    assert cfg.ranges.min_rotation_deg == 90.0
    literal = SimulationConfig(n_curves=1, ranges=ManeuverRanges(min_rotation_deg=0.0))
    for label in ("tumbling", "stabilizing", "accelerating"):
        ms = [draw_maneuver(label, generator(5, i, "curve"), cfg) for i in range(600)]
        turns = np.array([simulate.rotation_range_deg(m, cfg) for m in ms])
        assert turns.min() >= 90.0
        # The form is drawn before the redraws, so the damped share stays one half.
        if label != "tumbling":
            assert 0.42 < np.mean([m.kind.endswith("_damped") for m in ms]) < 0.58
        # Without the minimum, the same keys give the small turns the paper's
        # ranges allow (most of them oscillating forms with a short period).
        raw = [draw_maneuver(label, generator(5, i, "curve"), literal) for i in range(600)]
        small = np.array([simulate.rotation_range_deg(m, literal) for m in raw]) < 90.0
        assert small.any()
        # A draw that already turns far enough is kept unchanged.
        for m, r, s in zip(ms, raw, small, strict=True):
            if not s:
                assert m == r


def test_unreachable_minimum_rotation_is_a_one_line_error() -> None:
    # Beyond omega0_max x duration: refused before any work.
    with pytest.raises(InputError, match="min_rotation_deg = 90 is out of reach"):
        SimulationConfig(
            n_curves=1, ranges=ManeuverRanges(omega0_max_deg_s=0.5, min_rotation_deg=90.0)
        )
    # Within reach of tumbling but not of the damped form: refused at the draw.
    cfg = SimulationConfig(
        n_curves=1,
        ranges=ManeuverRanges(omega0_max_deg_s=1.0, period_max_s=1.0, min_rotation_deg=100.0),
    )
    assert (
        simulate.rotation_range_deg(draw_maneuver("tumbling", generator(0, 0, "curve"), cfg), cfg)
        >= 100.0
    )
    with pytest.raises(InputError, match="min_rotation_deg = 100"):
        for i in range(50):
            draw_maneuver("stabilizing", generator(0, i, "curve"), cfg)
    assert draw_maneuver("inactive", generator(0, 0, "curve"), cfg).kind == "inactive"


def test_configs_written_before_the_minimum_had_none() -> None:
    d = json.loads(SimulationConfig(n_curves=2).to_json())
    del d["ranges"]["min_rotation_deg"]
    assert SimulationConfig.from_json(json.dumps(d)).ranges.min_rotation_deg == 0.0


def test_orientation_and_axis_draws_are_uniform() -> None:
    rng = generator(11, 0, "test")
    axes = np.array([random_axis(rng) for _ in range(20000)])
    rots = np.array([random_rotation(rng) for _ in range(20000)])
    np.testing.assert_allclose(np.linalg.norm(axes, axis=1), 1.0, rtol=0, atol=1e-12)
    # Uniform on the sphere: mean 0, second moments I/3 (sampling error ~0.004).
    np.testing.assert_allclose(axes.mean(axis=0), 0.0, atol=0.03)
    np.testing.assert_allclose(axes.T @ axes / axes.shape[0], np.eye(3) / 3, atol=0.02)
    # Haar on SO(3): E[R] = 0 and E[R_ij^2] = 1/3; E[tr R] = 0, E[(tr R)^2] = 1.
    np.testing.assert_allclose(
        np.einsum("nij,nkj->nik", rots, rots), np.broadcast_to(np.eye(3), rots.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(rots), 1.0, atol=1e-12)
    np.testing.assert_allclose(rots.mean(axis=0), 0.0, atol=0.03)
    np.testing.assert_allclose((rots**2).mean(axis=0), 1.0 / 3.0, atol=0.02)
    trace = np.trace(rots, axis1=1, axis2=2)
    assert abs(trace.mean()) < 0.05 and abs((trace**2).mean() - 1.0) < 0.06


def test_stratified_split_takes_a_fifth_of_each_class() -> None:
    labels = (np.arange(7500) % 4).astype(np.int8)
    split = stratified_split(labels, 1, 0.2)
    assert split.dtype == np.uint8 and set(np.unique(split)) == {0, 1}
    for c in range(4):
        assert split[labels == c].sum() == 375
    assert np.array_equal(split, stratified_split(labels, 1, 0.2))
    assert not np.array_equal(split, stratified_split(labels, 2, 0.2))
    uneven = np.array([0] * 10 + [1] * 5 + [2] * 20, dtype=np.int8)
    s = stratified_split(uneven, 0, 0.2)
    assert [int(s[uneven == c].sum()) for c in range(3)] == [2, 1, 4]


def test_count_magnitude_peaks() -> None:
    t = np.linspace(0.0, 120.0, 1201)
    assert count_magnitude_peaks(np.full(t.size, 9.0)) == 0
    assert count_magnitude_peaks(np.full(t.size, np.inf)) == 0
    # Three brightenings of 1 mag (minima of the magnitude) stand out; ripples of 0.2 do not.
    three = 10.0 - 0.5 * np.cos(2 * np.pi * (t - 20.0) / 40.0) + 0.1 * np.sin(2 * np.pi * t / 3.0)
    assert count_magnitude_peaks(three) == 3
    assert count_magnitude_peaks(10.0 + 0.1 * np.sin(2 * np.pi * t / 3.0)) == 0
    # Samples reflecting nothing (inf) count as the faintest seen, not as gaps.
    glints = np.full(t.size, np.inf)
    glints[::50] = 12.0
    glints[[101, 502, 903]] = 8.0
    assert count_magnitude_peaks(glints) == 3


# --------------------------------------------------------------------------- the dataset file


def test_dataset_layout(ref: dict[str, Any], engine: Engine) -> None:
    t = 1200
    assert ref["counts"].shape == (N, t) and ref["counts"].dtype == np.int32
    assert (ref["counts"] >= 0).all() and ref["counts"].max() > 0
    assert ref["labels"].shape == (N,) and ref["labels"].dtype == np.int8
    assert ref["split"].shape == (N,) and ref["split"].dtype == np.uint8
    np.testing.assert_array_equal(ref["time_s"], np.arange(t) / 10.0)
    assert ref["class_names"] == CLASS_NAMES
    attrs = ref["attrs"]
    assert attrs["format"] == "rsolc-dataset"
    assert attrs["rsolc_version"] == rsolc.__version__
    assert ref["config"] == SimulationConfig(n_curves=N, seed=SEED)
    names = [f"series/{s}" for s in SERIES]
    names += [f"series/area_{m}" for m in engine.model.materials.names]
    assert sorted(k for k in ref if k.startswith("series/")) == sorted(names)
    for k in names:
        assert ref[k].shape == (N, t) and ref[k].dtype == np.float32, k
    meta = {
        "curve_index": (N,),
        "kind": (N,),
        "omega0_deg_s": (N,),
        "half_life_s": (N,),
        "period_s": (N,),
        "alpha_deg_s2": (N,),
        "axis": (N, 3),
        "initial_orientation": (N, 3, 3),
        "pass_id": (N,),
        "window_offset_s": (N,),
        "t0_unix": (N,),
        "peak_snr": (N,),
        "n_magnitude_peaks": (N,),
        "min_elevation_deg": (N,),
        "max_elevation_deg": (N,),
    }
    for k, shape in meta.items():
        assert ref[f"meta/{k}"].shape == shape, k
    np.testing.assert_array_equal(ref["meta/curve_index"], np.arange(N))


def test_classes_are_balanced_and_stored_by_name(ref: dict[str, Any]) -> None:
    labels = ref["labels"]
    np.testing.assert_array_equal(labels, np.arange(N) % 4)  # curve i: class i mod 4
    assert np.bincount(labels, minlength=4).tolist() == [N // 4] * 4
    kinds = [k.decode() for k in ref["meta/kind"]]
    assert [KIND_CLASS[k] for k in kinds] == [ref["class_names"][c] for c in labels]
    for c in range(4):
        assert ref["split"][labels == c].sum() == round(0.2 * N / 4)  # stratified 80/20
    np.testing.assert_array_equal(ref["split"], stratified_split(labels, SEED, 0.2))


def test_stored_parameters_orientation_and_axis(ref: dict[str, Any]) -> None:
    kinds = np.array([k.decode() for k in ref["meta/kind"]])
    w0, gamma = ref["meta/omega0_deg_s"], ref["meta/half_life_s"]
    period, alpha = ref["meta/period_s"], ref["meta/alpha_deg_s2"]
    assert ((w0 >= 0) & (w0 <= 30)).all()
    assert (w0[kinds == "inactive"] == 0).all()
    damped = np.char.endswith(kinds, "_damped")
    const = np.char.endswith(kinds, "_constant")
    assert ((gamma[damped] > 0) & (gamma[damped] <= 120)).all()
    assert ((period[damped] > 0) & (period[damped] <= 60)).all()
    assert (gamma[~damped] == 0).all() and (period[~damped] == 0).all()
    assert ((alpha[const] >= w0[const] / 240 - 1e-12) & (alpha[const] <= w0[const] / 30)).all()
    assert (alpha[~const] == 0).all()
    np.testing.assert_allclose(np.linalg.norm(ref["meta/axis"], axis=1), 1.0, atol=1e-12)
    r0 = ref["meta/initial_orientation"]
    np.testing.assert_allclose(
        r0 @ np.swapaxes(r0, 1, 2), np.broadcast_to(np.eye(3), r0.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(r0), 1.0, atol=1e-12)
    assert len({tuple(a) for a in ref["meta/axis"]}) == N  # each curve draws its own


def test_summaries_match_the_series(ref: dict[str, Any], engine: Engine) -> None:
    snr, el = ref["series/snr"], ref["series/elevation_deg"]
    np.testing.assert_allclose(ref["meta/peak_snr"], snr.max(axis=1), rtol=1e-6)
    np.testing.assert_allclose(ref["meta/min_elevation_deg"], el.min(axis=1), rtol=1e-6)
    np.testing.assert_allclose(ref["meta/max_elevation_deg"], el.max(axis=1), rtol=1e-6)
    peaks = ref["meta/n_magnitude_peaks"]
    assert peaks.dtype == np.int32 and (peaks >= 0).all()
    assert [
        count_magnitude_peaks(m.astype(np.float64)) for m in ref["series/magnitude"]
    ] == peaks.tolist()
    labels = ref["labels"]
    # A fixed attitude hardly flashes; a tumble does, many times in 120 s.
    inactive = peaks[labels == CLASS_NAMES.index("inactive")]
    assert np.median(inactive) == 0 and inactive.max() <= 2
    assert np.median(peaks[labels == CLASS_NAMES.index("tumbling")]) >= 3
    # The window lies in its pass: elevation, dark site, time, and 10 Hz interpolation.
    assert (el >= 30.0 - 1e-3).all() and (ref["series/sun_altitude_deg"] <= -12.0 + 1e-3).all()
    for i in range(N):
        arrays = engine.catalog.pass_arrays(int(ref["meta/pass_id"][i]))
        t = arrays["t_unix"]
        t0 = ref["meta/t0_unix"][i]
        assert t0 == pytest.approx(t[0] + ref["meta/window_offset_s"][i], abs=1e-6)
        assert t[0] - 1e-6 <= t0 and t0 + 119.9 <= t[-1] + 1e-6
        np.testing.assert_allclose(
            el[i], np.interp(t0 + ref["time_s"], t, arrays["elevation_deg"]), rtol=1e-6
        )
        # The TLE the pass came from is close to the curve (the pass id and epoch suffice).
        assert abs(engine.catalog.tle_epoch_unix[int(ref["meta/pass_id"][i])] - t0) < 3 * 86400
    # Mostly sunlit windows (counts carry a signal).
    assert (ref["series/illumination"] >= 0.5).mean(axis=1).min() >= 0.8 - 1e-6


def test_file_records_version_config_and_inputs(ref: dict[str, Any], job: JobInputs) -> None:
    attrs = ref["attrs"]
    assert attrs["rsolc_version"] == rsolc.__version__
    assert SimulationConfig.from_json(attrs["config"]) == SimulationConfig(n_curves=N, seed=SEED)
    inputs = json.loads(attrs["inputs"])
    digests = json.loads(attrs["input_sha256"])
    assert set(inputs) >= {"passes", "mesh", "materials", "telescope", "site", "tle"}
    for key, path in inputs.items():
        assert hashlib.sha256(Path(path).read_bytes()).hexdigest() == digests[key], key
    profiles = json.loads(attrs["profiles"])
    for key in ("materials", "telescope", "site"):
        assert profiles[key] == Path(getattr(job, key)).read_text(encoding="utf-8")


def test_config_in_the_file_regenerates_it(ref: dict[str, Any], tmp_path: Path) -> None:
    cfg = SimulationConfig.from_json(ref["attrs"]["config"])
    inputs = JobInputs(**json.loads(ref["attrs"]["inputs"]))
    again = simulate_dataset(cfg, inputs, tmp_path / "again.h5", shard_size=16)
    assert_same_curves(ref, read_dataset(again))


# --------------------------------------------------------------------------- reproducibility


def test_curves_do_not_depend_on_the_block(engine: Engine) -> None:
    cfg = SimulationConfig(n_curves=12, seed=SEED)
    args = (cfg, engine.catalog, engine.model, engine.telescope, engine.site)
    whole = simulate_block(0, 12, *args)
    part = simulate_block(5, 4, *args, threads=1)
    for k, v in whole.items():
        assert np.array_equal(v[5:9], part[k]), k


def test_workers_and_shard_size_do_not_change_the_result(
    ref: dict[str, Any], job: JobInputs, tmp_path: Path
) -> None:
    cfg = SimulationConfig(n_curves=N, seed=SEED)
    two = simulate_dataset(cfg, job, tmp_path / "w2.h5", workers=2, shard_size=SHARD)
    assert_same_curves(ref, read_dataset(two))
    uneven = simulate_dataset(cfg, job, tmp_path / "s7.h5", workers=2, shard_size=7)
    assert_same_curves(ref, read_dataset(uneven))


def test_another_seed_gives_other_curves(
    ref: dict[str, Any], job: JobInputs, tmp_path: Path
) -> None:
    other = read_dataset(
        simulate_dataset(
            SimulationConfig(n_curves=N, seed=SEED + 1),
            job,
            tmp_path / "other.h5",
            shard_size=SHARD,
        )
    )
    assert not np.array_equal(other["counts"], ref["counts"])
    assert not np.array_equal(other["meta/axis"], ref["meta/axis"])
    np.testing.assert_array_equal(other["labels"], ref["labels"])


def test_dask_scheduler_gives_the_same_result(
    ref: dict[str, Any], job: JobInputs, tmp_path: Path
) -> None:
    from distributed import LocalCluster

    seen: list[int] = []
    with LocalCluster(
        host="127.0.0.1", n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        out = simulate_dataset(
            SimulationConfig(n_curves=N, seed=SEED),
            job,
            tmp_path / "dask.h5",
            scheduler=cluster.scheduler_address,
            shard_size=SHARD,
            on_progress=seen.append,
        )
    assert sorted(seen) == [SHARD] * (N // SHARD)
    assert_same_curves(ref, read_dataset(out))


# --------------------------------------------------------------------------- interruption


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def test_interrupted_run_resumes_from_its_shards(
    ref: dict[str, Any], job: JobInputs, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cfg = SimulationConfig(n_curves=N, seed=SEED)
    out = tmp_path / "data.h5"
    parts = tmp_path / "data.h5.parts"

    def stop(count: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        simulate_dataset(cfg, job, out, shard_size=SHARD, on_progress=stop)
    assert not out.exists()
    assert leftovers(tmp_path) == [] and leftovers(parts) == []
    shards = sorted(parts.glob("shard-*.h5"))
    assert [p.name for p in shards] == ["shard-00000000.h5"]
    with h5py.File(shards[0], "r") as f:  # complete and readable
        assert (int(f.attrs["first"]), int(f.attrs["count"])) == (0, SHARD)
        np.testing.assert_array_equal(f["counts"][...], ref["counts"][:SHARD])
        np.testing.assert_array_equal(f["series/electrons"][...], ref["series/electrons"][:SHARD])

    # The same run again computes only the missing shards.
    ran: list[int] = []
    real = ds.run_shard

    def counting(cfg_json: str, inputs: JobInputs, first: int, *args: Any) -> Any:
        ran.append(first)
        return real(cfg_json, inputs, first, *args)

    monkeypatch.setattr(ds, "run_shard", counting)
    progress: list[int] = []
    simulate_dataset(cfg, job, out, shard_size=SHARD, on_progress=progress.append)
    assert ran == list(range(SHARD, N, SHARD))
    assert progress == [SHARD] * (N // SHARD)  # first: the curves already done
    assert not parts.exists() and leftovers(tmp_path) == []
    assert_same_curves(ref, read_dataset(out))


def test_leftovers_of_another_job_are_not_reused(
    ref: dict[str, Any], job: JobInputs, tmp_path: Path
) -> None:
    out = tmp_path / "data.h5"

    def stop(count: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        simulate_dataset(
            SimulationConfig(n_curves=N, seed=SEED + 5),
            job,
            out,
            shard_size=SHARD,
            on_progress=stop,
        )
    assert (tmp_path / "data.h5.parts" / "shard-00000000.h5").is_file()
    simulate_dataset(SimulationConfig(n_curves=N, seed=SEED), job, out, shard_size=SHARD)
    assert_same_curves(ref, read_dataset(out))


def test_existing_output_needs_overwrite(ref_path: Path, job: JobInputs, tmp_path: Path) -> None:
    out = tmp_path / "data.h5"
    out.write_bytes(b"keep me")
    cfg = SimulationConfig(n_curves=4, seed=1)
    with pytest.raises(InputError, match="--overwrite"):
        simulate_dataset(cfg, job, out, shard_size=SHARD)
    assert out.read_bytes() == b"keep me"
    assert not (tmp_path / "data.h5.parts").exists()
    simulate_dataset(cfg, job, out, shard_size=SHARD, overwrite=True)
    assert read_dataset(out)["counts"].shape == (4, 1200)
    with pytest.raises(InputError, match="does not exist"):
        simulate_dataset(cfg, job, tmp_path / "missing" / "x.h5")


# --------------------------------------------------------------------------- ECSV export


def test_exported_curve_holds_what_resimulates_it(
    ref_path: Path, ref: dict[str, Any], engine: Engine, tmp_path: Path
) -> None:
    i = 7  # a tumbling curve
    out = export_curve(ref_path, i, tmp_path / "c.ecsv")
    with pytest.raises(InputError, match="--overwrite"):
        export_curve(ref_path, i, out)
    rec = read_recording(out)
    np.testing.assert_array_equal(rec.counts, ref["counts"][i])
    np.testing.assert_array_equal(rec.time_s, ref["time_s"])
    for k in ref:
        if k.startswith("series/"):
            np.testing.assert_array_equal(rec.series[k[len("series/") :]], ref[k][i], err_msg=k)
    meta = rec.meta
    assert meta["class"] == CLASS_NAMES[ref["labels"][i]] == "tumbling"
    m = meta["maneuver"]
    assert m["kind"] == ref["meta/kind"][i].decode()
    for key in ("omega0_deg_s", "half_life_s", "period_s", "alpha_deg_s2"):
        assert m[key] == ref[f"meta/{key}"][i], key
    assert m["duration_s"] == 120.0
    np.testing.assert_array_equal(meta["axis"], ref["meta/axis"][i])
    np.testing.assert_array_equal(meta["initial_orientation"], ref["meta/initial_orientation"][i])
    assert meta["pass_id"] == ref["meta/pass_id"][i]
    assert meta["t0_unix"] == ref["meta/t0_unix"][i]
    assert meta["window_offset_s"] == ref["meta/window_offset_s"][i]
    # The element set, checksummed, is the one the pass was propagated from.
    tle = meta["tle"]
    for n, line in ((1, tle["line1"]), (2, tle["line2"])):
        assert line.startswith(f"{n} ") and len(line) == 69
        assert int(line[68]) == tle_checksum(line)
    assert tle["norad_id"] == 36508
    sets = [
        t for t in read_tles(json.loads(ref["attrs"]["inputs"])["tle"]) if t.line1 == tle["line1"]
    ]
    assert len(sets) == 1 and sets[0].line2 == tle["line2"]
    assert sets[0].epoch_unix == pytest.approx(
        engine.catalog.tle_epoch_unix[meta["pass_id"]], abs=1e-3
    )
    # Site, telescope, materials (text) and mesh (checksum) as used.
    for key in ("site", "telescope", "materials"):
        text = "\n".join(meta[key]["toml"]) + "\n"
        assert hashlib.sha256(text.encode("utf-8")).hexdigest() == meta[key]["sha256"], key
    mesh = meta["mesh"]
    assert hashlib.sha256(Path(mesh["path"]).read_bytes()).hexdigest() == mesh["sha256"]
    # ... which, with the configuration and the curve index, give the curve again.
    cfg = SimulationConfig.from_json(json.dumps(meta["config"]))
    again = simulate_block(
        meta["curve_index"], 1, cfg, engine.catalog, engine.model, engine.telescope, engine.site
    )
    np.testing.assert_array_equal(again["counts"][0], rec.counts)


# --------------------------------------------------------------------------- realism


def pearson(a: np.ndarray, b: np.ndarray) -> float:
    a = a - a.mean()
    b = b - b.mean()
    return float(np.dot(a, b) / np.sqrt(np.dot(a, a) * np.dot(b, b)))


def test_inactive_counts_follow_elevation(engine: Engine) -> None:
    """Fig. 7: with a fixed attitude the signal rises with elevation.

    Higher up, the range is shorter (1/R^2: about 1200 km at 30 deg against
    720 km overhead, up to 2.8x the flux) and the airmass lower (the zenith
    transmittance 0.8 to the power X: 0.64 at 30 deg, 0.8 overhead); both
    are monotonic in elevation. The BRDF term changes as the observer
    direction sweeps across the body and can reverse single curves (a face
    turning away, a glint), so the test asks for the median correlation, not
    every curve: 0.74-0.95 over 20 seeds here; 0.5 leaves room for other draws.
    Curves that reflect nothing (no lit face in view) have no correlation
    and are left out.
    """
    n = 48
    cfg = SimulationConfig(n_curves=n, seed=SEED, classes=("inactive",))
    block = simulate_block(0, n, cfg, engine.catalog, engine.model, engine.telescope, engine.site)
    assert set(block["labels"].tolist()) == {CLASS_NAMES.index("inactive")}
    e = block["series/electrons"].astype(np.float64)
    el = block["series/elevation_deg"].astype(np.float64)
    keep = [i for i in range(n) if e[i].std() > 0 and el[i].std() > 0]
    assert len(keep) >= n // 2
    r = np.array([pearson(e[i], el[i]) for i in keep])
    assert np.median(r) > 0.5
    assert (r > 0).mean() >= 0.6
    # The counts (with noise) follow too.
    c = block["counts"].astype(np.float64)
    rc = np.array([pearson(c[i], el[i]) for i in keep if c[i].std() > 0])
    assert np.median(rc) > 0.2


def test_tumble_at_12_deg_s_repeats_every_30_s(
    engine: Engine, monkeypatch: pytest.MonkeyPatch
) -> None:
    """360 deg / 12 deg/s = 30 s; the box also repeats after half a turn about
    a symmetry axis (15 s). The observer direction turns across the sky at
    up to about 1 deg/s (the Sun's drift is negligible), which beats with the
    spin, so a single curve's period can be off by 5-8 %; averaged over the
    curves the autocorrelation peaks within a few per cent of 30 s.

    The draws are the real ones (pass, window, axis, orientation) with the
    maneuver replaced by a 12 deg/s tumble."""
    real = simulate.draw_curve

    def forced(*args: Any, **kwargs: Any) -> Any:
        d = real(*args, **kwargs)
        return dataclasses.replace(
            d, maneuver=Maneuver("tumbling", omega0_deg_s=12.0, duration_s=120.0)
        )

    # simulate_block draws through the name it imported (rsolc.dataset.block).
    monkeypatch.setattr(block_module, "draw_curve", forced)
    n = 12
    cfg = SimulationConfig(n_curves=n, seed=SEED, classes=("tumbling",))
    block = simulate_block(0, n, cfg, engine.catalog, engine.model, engine.telescope, engine.site)
    np.testing.assert_array_equal(block["meta/omega0_deg_s"], 12.0)
    assert set(block["meta/kind"].tolist()) == {"tumbling"}
    lags = np.arange(1, 601)  # 0.1 .. 60 s
    window = (lags >= 100) & (lags <= 400)  # 10 .. 40 s

    def off(period: float) -> float:
        return min(abs(period - 30.0) / 30.0, abs(period - 15.0) / 15.0)

    acs, best = [], []
    for e in block["series/electrons"].astype(np.float64):
        if e.std() == 0:  # no lit face in view
            continue
        ac = np.array(
            [pearson(e[:-k], e[k:]) if e[:-k].std() > 0 and e[k:].std() > 0 else 0.0 for k in lags]
        )
        acs.append(ac)
        best.append(lags[window][np.argmax(ac[window])] / 10.0)
    assert len(acs) >= n // 2
    mean = np.mean(acs, axis=0)
    assert off(lags[window][np.argmax(mean[window])] / 10.0) < 0.03
    assert mean[window].max() > 0.6
    errors = np.array([off(b) for b in best])
    assert np.median(errors) < 0.04, best
    assert (errors < 0.08).mean() >= 0.75, best
