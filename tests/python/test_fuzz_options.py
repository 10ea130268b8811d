"""Values checked at the edge (issue 15): every numeric option of every command,
the telescope and site profiles, the simulation configuration and the signal
chain refuse non-finite, huge, tiny and negative values with one line.

Hypothesis draws the values from outside each option's documented range; each
is a run of ``rsolc_cli.main.main(argv)`` in process that must exit 2 with one
line naming the option, before any work.
"""

from __future__ import annotations

import dataclasses
import json
import math
import socket
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rsolc import load_satellite, load_site, load_telescope, observe
from rsolc.attitude.maneuvers import Maneuver
from rsolc.dataset.draws import ManeuverRanges, SimulationConfig
from rsolc.errors import InputError
from rsolc.paths import DEFAULT_MATERIALS, DEFAULT_MESH, DEFAULT_SITE, DEFAULT_TELESCOPE, data_path
from rsolc.radiometry import profiles
from rsolc_cli.simulate import check_scheduler, parse_scheduler

from .test_fuzz_outputs import call, one_line

FUZZ = settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

MESH = str(data_path(DEFAULT_MESH))
MEAS = str(data_path("brdf/synthetic_aluminum.csv"))


@dataclasses.dataclass(frozen=True)
class Numeric:
    """A numeric option: the command before it, its range and whether it is an integer."""

    command: tuple[str, ...]
    option: str
    lo: float
    hi: float
    integer: bool = False
    lo_open: bool = False

    def valid(self, x: float) -> bool:
        if not math.isfinite(x):
            return False
        return (x > self.lo if self.lo_open else x >= self.lo) and x <= self.hi


#: Each command runs with inputs that need not exist: the bad value is refused first.
SIM = ("simulate", "-q", "-o", "never.h5")
TRAIN = ("train", "data.h5", "-o", "never.keras")
EVAL = ("evaluate", "m.keras", "data.h5")
FIT = ("fit-brdf", MEAS)
NUMERIC = (
    Numeric(("mesh-info", MESH), "--scale", 1e-9, 1e3),
    Numeric(SIM, "--duration", 1.0, 3600.0),
    Numeric(SIM, "--rate", 0.1, 1000.0),
    Numeric(SIM, "--min-rotation", 0.0, 1e7),
    Numeric(SIM, "--min-elevation", 0.0, 89.0),
    Numeric(SIM, "--max-sun-altitude", -90.0, 0.0),
    Numeric(SIM, "--curves", 1, 1_000_000, integer=True),
    Numeric(SIM, "--workers", 1, 256, integer=True),
    Numeric(SIM, "--seed", 0, 2**63 - 1, integer=True),
    Numeric(("demo",), "--curves", 4, 10_000, integer=True),
    Numeric(("demo",), "--workers", 1, 256, integer=True),
    Numeric(FIT, "--c1", 0.0, 10.0),
    Numeric(FIT, "--c2", 0.0, 10.0),
    Numeric(FIT, "--w", 0.0, 2.0),
    Numeric(FIT, "--particles", 2, 1_000_000, integer=True),
    Numeric(FIT, "--iterations", 1, 1_000_000, integer=True),
    Numeric(FIT, "--runs", 1, 1_000_000, integer=True),
    Numeric(TRAIN, "--learning-rate", 0.0, 10.0, lo_open=True),
    Numeric(TRAIN, "--dropout", 0.0, 0.95),
    Numeric(TRAIN, "--activity-l2", 0.0, 1.0),
    Numeric(TRAIN, "--validation-fraction", 0.01, 0.5),
    Numeric(TRAIN, "--time-reversal", 0.0, 1.0),
    Numeric(TRAIN, "--epochs", 1, 1_000_000, integer=True),
    Numeric(TRAIN, "--batch-size", 1, 65536, integer=True),
    Numeric(TRAIN, "--patience", 1, 1_000_000, integer=True),
    Numeric(TRAIN, "--lr-patience", 0, 1_000_000, integer=True),
    Numeric(EVAL, "--gap-fraction", 0.0, 0.9),
    Numeric(EVAL, "--splits", 0, 1000, integer=True),
    Numeric(("export-curve", "data.h5", "-o", "never.ecsv"), "--index", 0, math.inf, integer=True),
    Numeric(("plot", "curve", "data.h5"), "--index", 0, math.inf, integer=True),
)

IDS = [f"{n.command[0]}{n.option}" for n in NUMERIC]

#: Text that is never a valid value of a float option.
NON_FINITE = st.sampled_from(["nan", "NaN", "inf", "-inf", "+inf", "Infinity", "1e999", "-1e999"])


def bad_values(spec: Numeric) -> st.SearchStrategy[str]:
    """Values from outside the option's range (non-finite, huge, tiny, negative)."""
    if spec.integer:
        lo = int(spec.lo)
        outside = [st.integers(max_value=lo - 1), st.integers(max_value=-(10**30))]
        if math.isfinite(spec.hi):
            hi = int(spec.hi)
            outside += [
                st.integers(min_value=hi + 1),
                st.integers(min_value=10**18, max_value=10**400).map(lambda n: n * (hi + 1)),
            ]
        return st.one_of(
            *(o.map(str) for o in outside), NON_FINITE, st.sampled_from(["1.5", "1e3"])
        )
    extremes = st.sampled_from(["1e308", "-1e308", "1e-300", "-1e-300", "5e-324", "-0.5"])
    return st.one_of(
        st.floats(allow_nan=True, allow_infinity=True).map(repr), NON_FINITE, extremes
    ).filter(lambda text: not spec.valid(float(text)))


@pytest.mark.parametrize("spec", NUMERIC, ids=IDS)
def test_numeric_options_refuse_values_outside_their_range(
    spec: Numeric,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)

    @FUZZ
    @given(value=bad_values(spec))
    def check(value: str) -> None:
        line = one_line(call(capsys, *spec.command, f"{spec.option}={value}", seconds=10))
        assert spec.option in line, line

    check()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("spec", NUMERIC, ids=IDS)
def test_numeric_option_ranges_are_shown_in_help(
    spec: Numeric, capsys: pytest.CaptureFixture[str]
) -> None:
    # A misspelt option would make the fuzzing above pass for the wrong reason.
    command = spec.command[:2] if spec.command[0] == "plot" else spec.command[:1]
    res = call(capsys, *command, "--help")
    assert res.status == 0 and spec.option in res.stdout


def test_simulate_refuses_a_dataset_of_absurd_size(capsys: pytest.CaptureFixture[str]) -> None:
    # Each option is in range; their product is not.
    res = call(capsys, *SIM, "--duration", "3600", "--rate", "1000")
    one_line(res, "samples per curve")


# --------------------------------------------------------------------------- --scheduler


MALFORMED = ["garbage", "tcp://", "tcp://host", "tcp://:8786", "tcp://h:0", "tcp://h:65536"]
MALFORMED += ["tcp://h:x", "udp://h:1", "tcp://a b:1", "tcp://h:1/path", "", "inproc://x"]


@pytest.mark.parametrize("address", MALFORMED)
def test_malformed_scheduler_is_one_line_before_connecting(
    address: str, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def no_network(*args: Any, **kwargs: Any) -> None:
        pytest.fail("a malformed address must not be connected to")

    monkeypatch.setattr(socket, "create_connection", no_network)
    one_line(call(capsys, *SIM, "--scheduler", address), "--scheduler", "tcp://HOST:PORT")


def test_scheduler_addresses_parse() -> None:
    assert parse_scheduler("tcp://127.0.0.1:8786") == ("127.0.0.1", 8786)
    assert parse_scheduler("10.0.0.2:8786") == ("10.0.0.2", 8786)
    assert parse_scheduler("tls://[::1]:8786") == ("::1", 8786)


def test_unreachable_scheduler_is_one_line_after_a_short_wait() -> None:
    with socket.socket() as s:  # a port nobody listens on: bound, never listening
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        address = f"tcp://127.0.0.1:{port}"
        with pytest.raises(InputError, match=f"cannot reach the dask scheduler at {address}"):
            check_scheduler(address, timeout_s=2.0)


# --------------------------------------------------------------------------- profiles


FIELDS = {"telescope": profiles._TELESCOPE_FIELDS, "site": profiles._SITE_FIELDS}
SHIPPED = {"telescope": data_path(DEFAULT_TELESCOPE), "site": data_path(DEFAULT_SITE)}
LOADERS = {"telescope": load_telescope, "site": load_site}


def _profile(table: str, key: str, value: str, tmp: Path) -> Path:
    """The shipped profile with ``key = value``."""
    lines = SHIPPED[table].read_text(encoding="utf-8").splitlines()
    found = [i for i, line in enumerate(lines) if line.split("=")[0].strip() == key]
    if found:
        lines[found[0]] = f"{key} = {value}"
    else:
        lines.append(f"{key} = {value}")
    path = tmp / f"{table}.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_every_profile_value_has_both_bounds() -> None:
    for table, fields in FIELDS.items():
        for f in fields:
            if f.kind is not str:
                assert f.minimum is not None and f.maximum is not None, f"{table}.{f.name}"
                assert f.minimum < f.maximum


EXTREME = [("telescope", "aperture_m", "1e308"), ("site", "r0_zenith_m", "1e-300")]
EXTREME += [("telescope", "integration_time_s", "1e300"), ("site", "t_sun_k", "1e-300")]
EXTREME += [("telescope", "full_well_e", "1e-300"), ("telescope", "pixel_pitch_m", "1e300")]
EXTREME += [("telescope", "aperture_m", "nan"), ("site", "r0_zenith_m", "inf")]


@pytest.mark.parametrize(("table", "key", "value"), EXTREME)
def test_extreme_profile_values_are_refused(
    table: str, key: str, value: str, tmp_path: Path
) -> None:
    path = _profile(table, key, value, tmp_path)
    with pytest.raises(InputError, match=rf"{table}\.{key}: expected a number"):
        LOADERS[table](path)


@pytest.mark.parametrize("table", ["telescope", "site"])
def test_profile_values_outside_their_bounds_are_refused(table: str, tmp_path: Path) -> None:
    numeric = [f for f in FIELDS[table] if f.kind is not str]

    @FUZZ
    @given(data=st.data())
    def check(data: st.DataObject) -> None:
        f = data.draw(st.sampled_from(numeric))
        assert f.minimum is not None and f.maximum is not None
        lo, hi = f.minimum, f.maximum
        if f.kind is int:
            ints = st.one_of(st.integers(max_value=int(lo) - 1), st.integers(min_value=int(hi) + 1))
            text = str(data.draw(ints))
        else:
            value = data.draw(
                st.one_of(
                    st.floats(max_value=lo, exclude_max=not f.exclusive_minimum, allow_nan=False),
                    st.floats(min_value=hi, exclude_min=True, allow_nan=False),
                )
            )
            text = {math.inf: "inf", -math.inf: "-inf"}.get(value, repr(value))
        path = _profile(table, f.name, text, tmp_path)
        with pytest.raises(InputError, match=rf"{table}\.{f.name}: expected"):
            LOADERS[table](path)

    check()


def test_bad_profile_through_the_cli_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tel = _profile("telescope", "aperture_m", "1e308", tmp_path)
    res = call(capsys, "simulate", "-q", "-n", "4", "--telescope", tel, "-o", tmp_path / "d.h5")
    one_line(res, "telescope.aperture_m", "1e+308")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["telescope.toml"]


# --------------------------------------------------------------------------- configuration


@pytest.mark.parametrize(
    ("kw", "needle"),
    [
        ({"duration_s": math.inf}, "duration_s"),
        ({"duration_s": math.nan}, "duration_s"),
        ({"duration_s": 1e6}, "duration_s"),
        ({"rate_hz": 1e7}, "rate_hz"),
        ({"rate_hz": -1.0}, "rate_hz"),
        ({"duration_s": 0.1, "rate_hz": 1.0}, "samples per curve"),
        ({"duration_s": 3600.0, "rate_hz": 100.0}, "samples per curve"),
        ({"n_curves": 10**7}, "n_curves"),
        ({"n_curves": 2.5}, "n_curves"),
        ({"n_curves": True}, "n_curves"),
        ({"seed": -1}, "seed"),
        ({"seed": 2**64}, "seed"),
        ({"test_fraction": math.nan}, "test_fraction"),
        ({"test_fraction": 0.0}, "test_fraction"),
        ({"ranges": "wide"}, "ranges"),
    ],
)
def test_simulation_config_refuses(kw: dict[str, Any], needle: str) -> None:
    with pytest.raises(InputError, match=needle):
        SimulationConfig(**{"n_curves": 4, **kw})


@pytest.mark.parametrize("field", [f.name for f in dataclasses.fields(ManeuverRanges)])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 1e308, -1.0, 10**400, "1", None])
def test_maneuver_ranges_refuse(field: str, value: Any) -> None:
    with pytest.raises(InputError, match=f"ranges.{field}"):
        ManeuverRanges(**{field: value})


def test_maneuver_ranges_keep_their_order() -> None:
    with pytest.raises(InputError, match="t_stop_max_s"):
        ManeuverRanges(t_stop_min_s=100.0, t_stop_max_s=50.0)


@pytest.mark.parametrize(
    ("kw", "needle"),
    [
        ({"omega0_deg_s": math.nan}, "omega0_deg_s"),
        ({"omega0_deg_s": 1e308}, "omega0_deg_s"),
        ({"half_life_s": -1.0}, "half_life_s"),
        ({"period_s": math.inf}, "period_s"),
        ({"alpha_deg_s2": "fast"}, "alpha_deg_s2"),
        ({"duration_s": 0.0}, "duration_s"),
        ({"duration_s": math.inf}, "duration_s"),
    ],
)
def test_maneuver_refuses(kw: dict[str, Any], needle: str) -> None:
    with pytest.raises(InputError, match=needle):
        Maneuver("tumbling", **kw)


GARBAGE = ["", "[]", "nul", '{"n_curves": 4, "bogus": 1}', '{"n_curves": "4"}', '{"ranges": 3}']
GARBAGE += ['{"n_curves": 4, "classes": "tumbling"}', '{"n_curves": 4, "ranges": {"x": 1}}']
GARBAGE += ["[" * 100_000, '{"n_curves": 4, "duration_s": 1e999}']


@pytest.mark.parametrize("text", GARBAGE)
def test_config_json_garbage_is_an_input_error(text: str) -> None:
    with pytest.raises(InputError, match="config"):
        SimulationConfig.from_json(text)


def test_valid_configs_round_trip() -> None:
    for cfg in (
        SimulationConfig(n_curves=7500),
        SimulationConfig(n_curves=3, seed=2**63 - 1, duration_s=3600.0, rate_hz=10.0),
        SimulationConfig(n_curves=1, ranges=ManeuverRanges(omega0_max_deg_s=0, min_rotation_deg=0)),
    ):
        assert SimulationConfig.from_json(cfg.to_json()) == cfg
    assert json.loads(SimulationConfig(n_curves=2).to_json())["ranges"]["min_rotation_deg"] == 90.0


# --------------------------------------------------------------------------- the signal chain


@pytest.fixture(scope="module")
def instrument() -> tuple[Any, Any, Any]:
    return (
        load_satellite(data_path(DEFAULT_MESH), data_path(DEFAULT_MATERIALS)),
        load_telescope(data_path(DEFAULT_TELESCOPE)),
        load_site(data_path(DEFAULT_SITE)),
    )


def _observe(sat: Any, tel: Any, site: Any) -> Any:
    n = 20
    sun = np.tile([0.3, 0.2, 0.93], (n, 1))
    obs = np.tile([0.1, -0.5, 0.86], (n, 1))
    return observe(sat, tel, site, sun, obs, 800.0, 30.0, angular_rate_deg_s=0.5, seed=0)


@pytest.mark.parametrize(
    ("part", "changes", "needle"),
    [
        ("telescope", {"aperture_m": 1e308}, "radiometry q_so"),
        ("site", {"r0_zenith_m": 1e-300}, "radiometry m0"),
    ],
)
def test_non_finite_signal_is_an_error_naming_what_made_it(
    instrument: tuple[Any, Any, Any], part: str, changes: dict[str, float], needle: str
) -> None:
    # Values the profile loader refuses, built around it: the chain's own guard.
    sat, tel, site = instrument
    if part == "telescope":
        tel = dataclasses.replace(tel, **changes)
    else:
        site = dataclasses.replace(site, **changes)
    with pytest.raises(InputError, match=f"not finite: {needle}") as info:
        _observe(sat, tel, site)
    assert tel.name in str(info.value) and site.name in str(info.value)


def test_profile_bounds_keep_the_signal_finite(instrument: tuple[Any, Any, Any]) -> None:
    """The corners of the profile bounds give a finite signal (the bounds are tight enough)."""
    sat, tel, site = instrument
    kept = [f for f in FIELDS["telescope"] if f.kind is float and "lambda" not in f.name]
    lows = {f.name: f.maximum if f.exclusive_minimum else f.minimum for f in kept}
    highs = {f.name: f.maximum for f in kept}
    skies = ({"r0_zenith_m": 1e-3, "t_sun_k": 1000.0}, {"r0_zenith_m": 2.0, "t_sun_k": 50000.0})
    for corner in (lows, highs):
        for sky in skies:
            res = _observe(
                sat, dataclasses.replace(tel, **corner), dataclasses.replace(site, **sky)
            )
            assert np.isfinite(res.electrons).all() and np.isfinite(res.variance).all()


# --------------------------------------------------------------------------- fit-brdf, plot brdf


@pytest.mark.parametrize(
    "bound", ["n=-1e308:1e308", "sigma=1e-300:1e300", "rho_d=0:1e308", "B=0:1e7", "k=-1:2"]
)
def test_fit_brdf_search_box_has_limits(
    bound: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    res = call(capsys, "fit-brdf", MEAS, "--bound", bound, "-o", tmp_path / "m.json", "--quiet")
    one_line(res, "--bound", "must lie in")
    assert list(tmp_path.iterdir()) == []


def test_plot_brdf_theta_i_outside_its_range(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    material = tmp_path / "m.json"
    keys = ("n", "k", "sigma", "psi", "omega", "B", "rho_d", "rho_v")
    values = (3.75, 4.47, 0.15, 0.13, 0.04, 0.01, 0.004, 0.003)
    material.write_text(json.dumps(dict(zip(keys, values, strict=True))), encoding="utf-8")
    outside = st.one_of(
        st.floats(allow_nan=True).filter(lambda x: not 0.0 <= x < 90.0).map(repr), NON_FINITE
    )

    @FUZZ
    @given(value=outside)
    def check(value: str) -> None:
        res = call(capsys, "plot", "brdf", material, f"--theta-i={value}", "-o", tmp_path / "b.png")
        one_line(res, "--theta-i")

    check()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json"]
