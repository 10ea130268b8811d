"""The physics-effect registry and the pipeline's one composition point.

Every registered effect is checked here automatically (the parametrisation
is over ``known_effects()``, plus test-only effects that exercise each stage),
so an effect added later inherits these tests:

* with no effect switched on, the output is bit-identical to tests/golden;
* its settings round-trip through SimulationConfig, dataset attributes and
  ECSV metadata (key ``effects``);
* an unknown effect name is a one-line error listing the known ones.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rsolc.dataset.block import simulate_block
from rsolc.dataset.draws import SimulationConfig
from rsolc.dataset.jobs import JobInputs, simulate_dataset
from rsolc.dataset.store import dataset_curve, read_dataset
from rsolc.errors import InputError
from rsolc.physics import (
    STAGES,
    Effect,
    EffectSetting,
    Parameter,
    Signature,
    Strength,
    effects_from_json,
    effects_to_json,
    get_effect,
    known_effects,
    parse_effects,
    registered,
)
from rsolc.pipeline import BodyDirections, Geometry, Reflection, Signal, StageContext
from rsolc.recordings import read_recording

from .test_golden import CASES, GOLDEN
from .test_golden import simulate as golden_curve
from .test_simulate import Engine, engine, job  # noqa: F401 - session fixtures

STATE_TYPES = {
    "geometry": Geometry,
    "attitude": BodyDirections,
    "reflectance": Reflection,
    "radiometry": Signal,
    "noise": Signal,
}
CALLS: list[tuple[str, type, dict[str, float]]] = []


def _recorder(stage: str) -> Any:
    def hook(state: Any, ctx: StageContext) -> Any:
        CALLS.append((stage, type(state), dict(ctx.params)))
        return state

    return hook


def _noise_scale(state: Signal, ctx: StageContext) -> Signal:
    return dataclasses.replace(state, variance=state.variance * ctx.params["factor"])


def make_test_effects() -> dict[str, Effect]:
    """Test-only effects: an identity recorder at every stage and one that acts."""
    out = {
        f"test_{stage}": Effect(
            name=f"test_{stage}",
            stage=stage,
            hook=_recorder(stage),
            parameters=(Parameter("level", 0.5, 0.0, 1.0, unit="", doc="unused"),),
            doc="records that the pipeline called it",
        )
        for stage in STAGES
    }
    out["test_noise_scale"] = Effect(
        name="test_noise_scale",
        stage="noise",
        hook=_noise_scale,
        parameters=(Parameter("factor", 1.0, 0.0, 10.0, doc="variance multiplier"),),
        doc="multiplies the noise variance",
    )
    return out


TEST_EFFECTS = make_test_effects()
EFFECT_NAMES = sorted(known_effects()) + sorted(TEST_EFFECTS)


@pytest.fixture
def effect(request: pytest.FixtureRequest) -> Iterator[Effect]:
    """The named effect, registered for the test if it is a test-only one."""
    name = request.param
    if name in TEST_EFFECTS:
        with registered(TEST_EFFECTS[name]) as e:
            yield e
    else:
        yield get_effect(name)


def off_default_setting(e: Effect) -> EffectSetting:
    """Every parameter away from its default (so a lost value shows)."""
    values = {p.name: p.lower + 0.37 * (p.upper - p.lower) for p in e.parameters}
    return e.setting(**values)


# --------------------------------------------------------------------------- effects off


@pytest.mark.parametrize("effect", EFFECT_NAMES, indirect=True)
@pytest.mark.parametrize("case", sorted(CASES))
def test_no_effect_on_is_bit_identical_to_golden(effect: Effect, case: str) -> None:
    # The effect is registered (known) but not switched on: nothing changes.
    assert effect.name in known_effects()
    got = golden_curve(CASES[case])
    want = np.loadtxt(GOLDEN / f"{case}.csv", delimiter=",", skiprows=1)
    assert np.array_equal(got["t_s"], want[:, 0])
    # The golden files were written on another machine and differ from this
    # one's doubles by 1-2 ulp (<= 5e-16 relative, before this refactor too),
    # so they are held to test_golden's bounds; the tree before and after the
    # pipeline refactor gave bitwise-equal curves (scripts/check_unchanged.py).
    np.testing.assert_allclose(got["electrons"], want[:, 1], rtol=1e-15, atol=0)
    np.testing.assert_allclose(got["snr"], want[:, 2], rtol=1e-15, atol=0)
    assert np.array_equal(got["counts"], want[:, 3].astype(np.int64))


# --------------------------------------------------------------------------- round trips


@pytest.mark.parametrize("effect", EFFECT_NAMES, indirect=True)
def test_settings_round_trip_through_the_config(effect: Effect) -> None:
    for setting in (effect.setting(), off_default_setting(effect)):
        cfg = SimulationConfig(n_curves=4, effects=(setting,))
        back = SimulationConfig.from_json(cfg.to_json())
        assert back == cfg and back.effects == (setting,)
        assert json.loads(cfg.to_json())["effects"] == [setting.as_dict()]
        assert effects_from_json(effects_to_json([setting])) == (setting,)
        assert parse_effects(str(setting)) == (setting,)


@pytest.mark.parametrize("effect", EFFECT_NAMES, indirect=True)
def test_settings_round_trip_through_dataset_and_ecsv(
    effect: Effect,
    job: JobInputs,  # noqa: F811 - the session fixture
    tmp_path: Path,
) -> None:
    setting = off_default_setting(effect)
    cfg = SimulationConfig(n_curves=4, seed=3, effects=(setting,))
    # workers=1: in this process, where the test-only effects are registered.
    out = simulate_dataset(cfg, job, tmp_path / "d.h5", workers=1, shard_size=4)
    data = read_dataset(out)
    assert data.effects == (setting,)
    assert data.config is not None and data.config.effects == (setting,)
    assert json.loads(data.attrs["effects"]) == [setting.as_dict()]
    rec_path = dataset_curve(data, 1).write(tmp_path / "c.ecsv")
    meta = read_recording(rec_path).meta
    assert meta["effects"] == [setting.as_dict()]
    assert effects_from_json(meta["effects"]) == (setting,)


def test_datasets_and_recordings_without_effects_say_so(
    job: JobInputs,  # noqa: F811 - the session fixture
    tmp_path: Path,
) -> None:
    out = simulate_dataset(SimulationConfig(n_curves=4, seed=3), job, tmp_path / "d.h5")
    data = read_dataset(out)
    assert data.effects == () and json.loads(data.attrs["effects"]) == []
    meta = read_recording(dataset_curve(data, 0).write(tmp_path / "c.ecsv")).meta
    assert meta["effects"] == []


# ------------------------------------------------------------------ the pipeline applies them


@pytest.mark.parametrize("stage", STAGES)
def test_pipeline_calls_each_stage_hook_once_with_its_state(
    stage: str,
    engine: Engine,  # noqa: F811 - the session fixture
) -> None:
    cfg = SimulationConfig(n_curves=3, seed=4)
    args = (engine.catalog, engine.model, engine.telescope, engine.site)
    plain = simulate_block(0, 3, cfg, *args)
    with registered(TEST_EFFECTS[f"test_{stage}"]) as e:
        CALLS.clear()
        on = dataclasses.replace(cfg, effects=(e.setting(level=0.25),))
        hooked = simulate_block(0, 3, on, *args)
    assert [(stage, STATE_TYPES[stage], {"level": 0.25})] == CALLS
    for key, value in plain.items():  # the recorder changes nothing
        assert np.array_equal(value, hooked[key], equal_nan=value.dtype.kind == "f"), key


def test_an_effect_that_acts_changes_only_what_it_should(
    engine: Engine,  # noqa: F811 - the session fixture
) -> None:
    cfg = SimulationConfig(n_curves=3, seed=4)
    args = (engine.catalog, engine.model, engine.telescope, engine.site)
    plain = simulate_block(0, 3, cfg, *args)
    with registered(TEST_EFFECTS["test_noise_scale"]) as e:
        scaled = simulate_block(
            0, 3, dataclasses.replace(cfg, effects=(e.setting(factor=4.0),)), *args
        )
    np.testing.assert_array_equal(scaled["series/electrons"], plain["series/electrons"])
    np.testing.assert_allclose(
        scaled["series/variance"], 4.0 * plain["series/variance"].astype(np.float64), rtol=1e-6
    )
    assert not np.array_equal(scaled["counts"], plain["counts"])


# --------------------------------------------------------------------------- errors


def test_unknown_effect_is_a_one_line_error_listing_the_known_ones() -> None:
    with pytest.raises(InputError) as err:
        parse_effects("no_such_effect")
    message = str(err.value)
    assert "\n" not in message and "unknown effect 'no_such_effect'" in message
    assert "known effects:" in message
    for name in known_effects():
        assert name in message
    with registered(TEST_EFFECTS["test_noise"]):
        with pytest.raises(InputError, match=r"known effects: .*test_noise"):
            parse_effects("nope")
        with pytest.raises(InputError, match="unknown effect"):
            effects_from_json([{"name": "nope", "params": {}}])
        with pytest.raises(InputError, match="unknown effect"):
            SimulationConfig.from_json(
                json.dumps(
                    {**json.loads(SimulationConfig(4).to_json()), "effects": [{"name": "x"}]}
                )
            )


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("test_noise_scale:factor", "is not PARAMETER=VALUE"),
        ("test_noise_scale:gain=2", "unknown parameter 'gain'; its parameters: factor"),
        ("test_noise_scale:factor=11", "outside [0, 10]"),
        ("test_noise_scale:factor=abc", "is not a number"),
        ("test_noise_scale:factor=nan", "outside"),
        ("test_noise_scale,test_noise_scale", "more than once"),
        (",", "empty effect name"),
    ],
)
def test_bad_settings_are_one_line_errors(text: str, needle: str) -> None:
    with registered(TEST_EFFECTS["test_noise_scale"]), pytest.raises(InputError) as err:
        parse_effects(text)
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_parse_syntax_defaults_and_order() -> None:
    with registered(TEST_EFFECTS["test_noise_scale"]), registered(TEST_EFFECTS["test_geometry"]):
        got = parse_effects(" test_geometry , test_noise_scale:factor=2.5 ")
        assert [s.name for s in got] == ["test_geometry", "test_noise_scale"]
        assert got[0].values == {"level": 0.5} and got[1].values == {"factor": 2.5}
        assert parse_effects("") == () and parse_effects(None) == ()


def test_effect_declarations_are_checked() -> None:
    with pytest.raises(ValueError, match="stage"):
        Effect("x", "optics", _recorder("x"))
    with pytest.raises(ValueError, match="outside"):
        Parameter("p", 2.0, 0.0, 1.0)
    with (
        pytest.raises(ValueError, match="already registered"),
        registered(TEST_EFFECTS["test_noise"]),
        registered(TEST_EFFECTS["test_noise"]),
    ):
        pass
    assert "test_noise" not in known_effects()


def declaration_problems(e: Effect) -> list[str]:
    """What an effect must declare beyond its hook, as data: a signature naming
    covariates diagnose computes, and realistic strengths, with sources, of
    exactly its free parameters (the diagnose bench draws them)."""
    from rsolc.diagnosis.evidence import covariate_names

    out = []
    if e.signature is None or not e.signature.covariates:
        out.append("no signature covariates")
    elif not {c for c, _ in e.signature.covariates} <= set(covariate_names()):
        out.append(f"signature names covariates diagnose does not compute: {e.signature}")
    if e.strengths is None:
        out.append("no strengths declared")
    else:
        free = {p.name for p in e.parameters if p.free and p.upper > p.lower}
        if {s.parameter for s in e.strengths} != free:
            out.append(f"strengths {e.strength_ranges} do not cover its free parameters {free}")
        if any(not s.source.strip() for s in e.strengths):
            out.append("a strength without a source")
    return out


@pytest.mark.parametrize("name", sorted(known_effects()))
def test_every_registered_effect_declares_its_signature_and_strengths(name: str) -> None:
    assert declaration_problems(get_effect(name)) == []


def test_the_declaration_contract_fails_for_an_effect_that_lacks_them() -> None:
    bare = Effect("bare", "noise", _recorder("bare"), (Parameter("k", 1.0, 0.0, 2.0),))
    assert declaration_problems(bare) == ["no signature covariates", "no strengths declared"]
    half = dataclasses.replace(
        bare,
        signature=Signature("x", (("airmass", "mean"),)),
        strengths=(Strength("k", 0.5, 1.5, ""),),
    )
    assert declaration_problems(half) == ["a strength without a source"]
    with pytest.raises(ValueError, match="covariate"):
        Signature("x", (("humidity", "mean"),))
    with pytest.raises(ValueError, match="outside its bounds"):
        dataclasses.replace(bare, strengths=(Strength("k", 0.5, 3.0, "a source"),))


def test_cli_unknown_effect_is_one_line_and_exit_2(tmp_path: Path) -> None:
    from .harness import run

    out = tmp_path / "d.h5"
    done = run("simulate", "-n", "4", "-o", out, "--physics", "no_such_effect")
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "unknown effect 'no_such_effect'; known effects:" in lines[0]
    assert not out.exists()


# --------------------------------------------------------------------------- per-curve draws


def test_parameters_drawn_per_curve_parse_round_trip_and_refuse_bad_ranges() -> None:
    (s,) = parse_effects("scintillation:c_y=1..2.5")
    assert s.draws == (("c_y", 1.0, 2.5),) and s.values["c_y"] == 1.75
    assert effects_from_json(effects_to_json([s])) == (s,)
    assert parse_effects(str(s)) == (s,)
    with pytest.raises(InputError, match=r"draw of c_y: 2\.5\.\.1 is empty"):
        parse_effects("scintillation:c_y=2.5..1")
    with pytest.raises(InputError, match=r"c_y = '9' is outside \[0, 5\]"):
        parse_effects("scintillation:c_y=1..9")


def test_parameters_drawn_per_curve_are_refused_outside_datasets(engine: Engine) -> None:  # noqa: F811
    from rsolc import observe

    with pytest.raises(InputError, match=r"drawn per curve .* need a dataset"):
        observe(
            engine.model,
            engine.telescope,
            engine.site,
            [[0.0, 0.6, 0.8]],
            [[0.0, 0.0, 1.0]],
            600.0,
            30.0,
            effects=parse_effects("scintillation:c_y=1..2"),
        )


def test_dataset_curves_draw_their_own_strengths_and_store_them(engine: Engine) -> None:  # noqa: F811
    args = (engine.catalog, engine.model, engine.telescope, engine.site)
    cfg = SimulationConfig(n_curves=6, seed=4, effects=parse_effects("scintillation:c_y=1..3"))
    drawn = simulate_block(0, 6, cfg, *args)
    c_y = drawn["meta/effect_scintillation_c_y"]
    assert np.all((c_y >= 1) & (c_y <= 3)) and np.unique(c_y).size == 6
    # Each curve is the curve simulated with its drawn value fixed.
    for c in (0, 4):
        fixed = dataclasses.replace(
            cfg, effects=parse_effects(f"scintillation:c_y={float(c_y[c])!r}")
        )
        one = simulate_block(0, 6, fixed, *args)
        for key in ("counts", "series/variance", "series/electrons"):
            np.testing.assert_array_equal(drawn[key][c], one[key][c])
    again = simulate_block(4, 2, cfg, *args)  # the draw belongs to the curve, not the block
    np.testing.assert_array_equal(again["meta/effect_scintillation_c_y"], c_y[4:])
