"""Training, evaluation and classification end to end on a small dataset."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")

from rsolc.dataset.draws import SimulationConfig
from rsolc.dataset.jobs import prepare_job, simulate_dataset
from rsolc.dataset.store import export_curve, read_dataset
from rsolc.errors import InputError
from rsolc.ml.architectures import Hyper
from rsolc.ml.classifier import exported_path, load_classifier, sidecar_path
from rsolc.ml.preprocess import Preprocessing, prepare, random_gaps, resample
from rsolc.ml.training import export_model, load_keras, train
from rsolc.rng import generator

from .harness import run


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("ml")
    job = prepare_job(
        start="2015-09-01T00:00:00Z", end="2015-12-01T00:00:00Z", cache_dir=str(root / "cache")
    )
    data = root / "small.h5"
    simulate_dataset(SimulationConfig(n_curves=60, seed=5), job, data, shard_size=30)
    model = root / "paper.keras"
    result = train(
        data, model, arch="paper", seed=3, hyper=Hyper(max_epochs=3, patience=2, batch_size=16)
    )
    export_model(model)
    return {"root": root, "data": data, "model": model, "result": result}


def test_training_writes_model_sidecar_and_weights(small: dict[str, Any]) -> None:
    model = small["model"]
    assert model.is_file() and sidecar_path(model).is_file() and exported_path(model).is_file()
    meta = json.loads(sidecar_path(model).read_text(encoding="utf-8"))
    assert meta["format"] == "rsolc-model"
    assert meta["arch"] == "paper"
    assert meta["class_names"] == ["accelerating", "inactive", "stabilizing", "tumbling"]
    assert meta["preprocessing"]["length"] == 1200
    assert 1 <= small["result"].epochs <= 3


def test_cpp_forward_pass_matches_keras(small: dict[str, Any]) -> None:
    data = read_dataset(small["data"])
    clf = load_classifier(small["model"])
    x = prepare(data["counts"][:20].astype(np.float64), clf.preprocessing)
    keras_p = np.asarray(load_keras(small["model"])(x, training=False))
    cpp_p = clf.probabilities(x)
    np.testing.assert_allclose(cpp_p, keras_p, atol=1e-5, rtol=0)
    np.testing.assert_allclose(cpp_p.sum(axis=1), 1.0, atol=1e-12)


def test_save_and_load_give_identical_predictions(small: dict[str, Any], tmp_path: Path) -> None:
    data = read_dataset(small["data"])
    x = prepare(
        data["counts"][:10].astype(np.float64), load_classifier(small["model"]).preprocessing
    )
    a = load_keras(small["model"])(x, training=False)
    copy = tmp_path / "copy.keras"
    load_keras(small["model"]).save(copy)
    b = load_keras(copy)(x, training=False)
    assert np.array_equal(np.asarray(a), np.asarray(b))


def test_evaluate_reports_the_paper_metrics(small: dict[str, Any], tmp_path: Path) -> None:
    out = tmp_path / "eval.json"
    res = run("evaluate", str(small["model"]), str(small["data"]), "-o", str(out))
    assert res.returncode == 0, res.stderr
    doc = json.loads(out.read_text(encoding="utf-8"))
    assert 0.0 <= doc["accuracy"] <= 1.0
    assert doc["class_order"] == ["accelerating", "inactive", "stabilizing", "tumbling"]
    cm = np.array(doc["confusion"])
    assert cm.shape == (4, 4)
    np.testing.assert_allclose(cm.sum(axis=1), 1.0)
    assert set(doc["inactive_by_peak_snr"]) == {"<15", "15-20", "20-25", "25-30", ">=30"}
    assert set(doc["inactive_by_magnitude_peaks"]) == {"<=1", ">=2"}
    assert doc["curves"] == 12  # 20 % of 60
    assert out.with_suffix(".png").is_file()
    # --json: the same document on stdout alone, or in a file beside the summary.
    argv = ("evaluate", str(small["model"]), str(small["data"]))
    to_stdout = run(*argv, "--json", "-")
    assert to_stdout.returncode == 0 and to_stdout.stderr == "", to_stdout.stderr
    assert json.loads(to_stdout.stdout) == doc
    target = tmp_path / "e.json"
    to_file = run(*argv, "--json", str(target))
    assert to_file.returncode == 0, to_file.stderr
    assert to_file.stdout.startswith("paper on 12 test curves: accuracy ")
    assert to_file.stdout.endswith(f"wrote {target}\n")
    assert json.loads(target.read_text(encoding="utf-8")) == doc
    # The old flag before the arguments still prints it; the model is not the output.
    old = run("evaluate", "--json", *argv[1:])
    assert old.returncode == 0 and "--json without a value is deprecated" in old.stderr
    assert old.stdout == to_stdout.stdout
    assert run(*argv, "--json", str(small["model"]), "--overwrite").returncode == 2


def test_classify_ecsv_and_plain_csv(small: dict[str, Any], tmp_path: Path) -> None:
    ecsv = tmp_path / "c.ecsv"
    export_curve(small["data"], 1, ecsv)
    data = read_dataset(small["data"])
    csv = tmp_path / "c.csv"
    lines = ["time,counts"] + [
        f"{t:.1f},{c}" for t, c in zip(data["time_s"], data["counts"][1], strict=True)
    ]
    csv.write_text("\n".join(lines) + "\n", encoding="utf-8")
    res = run("classify", str(ecsv), str(csv), "--model", str(small["model"]), "--json", "-")
    assert res.returncode == 0, res.stderr
    rows = json.loads(res.stdout)
    assert len(rows) == 2
    for r in rows:
        assert abs(sum(r["probabilities"].values()) - 1.0) < 1e-9
    # Same curve, same counts: the same answer from both formats.
    assert rows[0]["probabilities"] == pytest.approx(rows[1]["probabilities"], abs=1e-9)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("t,counts\n0,1\n0.1,2\n", "time"),
        ("time,counts\n0,1\n0,2\n", "bad.csv:3: duplicated time"),
        ("time,counts\n" + "".join(f"{i / 10},nan\n" for i in range(1300)), "NaN"),
        ("time,counts\n" + "".join(f"{i / 10},{5 + i % 3}\n" for i in range(50)), "at least 20 s"),
    ],
)
def test_classify_bad_input_is_one_line_exit_2(
    small: dict[str, Any], tmp_path: Path, content: str, message: str
) -> None:
    f = tmp_path / "bad.csv"
    f.write_text(content, encoding="utf-8")
    res = run("classify", str(f), "--model", str(small["model"]))
    assert res.returncode == 2
    assert len(res.stderr.strip().splitlines()) == 1
    assert message in res.stderr
    assert "Traceback" not in res.stderr


def test_not_an_rsolc_model(tmp_path: Path, small: dict[str, Any]) -> None:
    fake = tmp_path / "fake.keras"
    fake.write_bytes(b"not a model")
    with pytest.raises(InputError, match="not an rsolc model"):
        load_classifier(fake)
    with pytest.raises(InputError, match="not an rsolc model"):
        load_keras(fake)
    res = run("classify", str(small["data"]), "--model", str(fake))
    assert res.returncode == 2


def test_safe_mode_refuses_code_in_a_model_file(tmp_path: Path) -> None:
    import keras

    m = keras.Sequential([keras.Input(shape=(4,)), keras.layers.Lambda(lambda x: x * 2)])
    path = tmp_path / "lambda.keras"
    m.save(path)
    with pytest.raises(InputError, match="not an rsolc model"):
        load_keras(path)


def test_random_gaps_remove_the_asked_share() -> None:
    rng = generator(1, 0, "test")
    x = np.ones((50, 1200))
    g = random_gaps(x, rng, 0.2, exact=True)
    share = np.isnan(g).mean(axis=1)
    assert np.all(share <= 0.2 + 1e-9)
    assert np.median(share) > 0.15


def test_preprocessing_fills_gaps_and_flags_them() -> None:
    pre = Preprocessing(channels=("counts", "mask"))
    c = np.linspace(0, 100, 1200)[None, :].copy()
    c[0, 300:400] = np.nan
    x = prepare(c, pre)
    assert x.shape == (1, 1200, 2)
    assert np.all(np.isfinite(x))
    assert x[0, 350, 1] == 0.0 and x[0, 10, 1] == 1.0


def test_resample_keeps_gaps_and_the_grid() -> None:
    pre = Preprocessing(length=100, rate_hz=10.0)
    t = np.arange(0, 10.0, 0.05)  # 20 Hz recording
    v = np.sin(t)
    v[40:60] = np.nan
    r = resample(t, v, pre)
    assert r.shape == (100,)
    assert np.isnan(r[25])
    np.testing.assert_allclose(r[5], np.sin(0.5), atol=1e-9)


def test_classify_shipped_samples_picks_the_model_by_columns() -> None:
    from rsolc.paths import data_path

    samples = sorted(data_path("samples").glob("sample_*.ecsv")) + sorted(
        data_path("samples").glob("sample_*.csv")
    )
    assert len(samples) == 8
    res = run("classify", *map(str, samples), "--json", "-")
    assert res.returncode == 0, res.stderr
    rows = json.loads(res.stdout)
    assert [Path(r["model"]).name for r in rows] == ["rsolc.keras"] * 4 + ["counts.keras"] * 4
    for r in rows:
        assert r["class"] in r["probabilities"]
        assert abs(sum(r["probabilities"].values()) - 1.0) < 1e-9


def test_evaluate_splits_retrains_and_reports_spread(small: dict[str, Any]) -> None:
    from rsolc.ml.evaluation import evaluate_splits

    # Two splits, the small model's settings (3 epochs): the machinery, not the score.
    res = evaluate_splits(small["model"], small["data"], 2, seed=1)
    assert res["splits"] == 2
    assert len(res["accuracies"]) == 2
    assert 0.0 <= res["accuracy_mean"] <= 1.0
    assert res["accuracy_std"] >= 0.0
    assert set(res["per_class_mean"]) == {"accelerating", "inactive", "stabilizing", "tumbling"}


def test_evaluate_refuses_a_test_split_that_may_hold_training_curves(
    small: dict[str, Any], tmp_path: Path
) -> None:
    from rsolc.ml.evaluation import evaluate

    # Same seed as the model's dataset, fewer curves: its first curves are the
    # model's, split differently.
    job = prepare_job(
        start="2015-09-01T00:00:00Z",
        end="2015-12-01T00:00:00Z",
        cache_dir=str(small["root"] / "cache"),
    )
    overlap = tmp_path / "overlap.h5"
    simulate_dataset(SimulationConfig(n_curves=40, seed=5), job, overlap, shard_size=40)
    with pytest.raises(InputError, match="same seed"):
        evaluate(small["model"], overlap)
    other = tmp_path / "other.h5"
    simulate_dataset(SimulationConfig(n_curves=40, seed=6), job, other, shard_size=40)
    res = evaluate(small["model"], other)
    assert res["training_dataset"]["seed"] == 5 and res["curves"] == 8


def test_mirrored_labels_swap_accelerating_and_stabilizing() -> None:
    from rsolc.ml.classifier import mirrored_labels

    names = ("accelerating", "inactive", "stabilizing", "tumbling")
    assert mirrored_labels(names).tolist() == [2, 1, 0, 3]
    # Without its mirror class a curve is never reversed (-1).
    assert mirrored_labels(("inactive", "stabilizing")).tolist() == [0, -1]


def test_fresh_noise_redraws_the_stored_noise_model(small: dict[str, Any]) -> None:
    from rsolc import _core
    from rsolc.ml.training import _telescope_of

    data = read_dataset(small["data"])
    tel = _telescope_of(data)
    mean = data["series/electrons"].astype(np.float64)
    var = data["series/variance"].astype(np.float64)
    stored = data["counts"].astype(np.float64)
    _, a = _core.digital_counts(mean, var, 12345, 0, tel.full_well_e, tel.adc_bits, 1)
    _, b = _core.digital_counts(mean, var, 12345, 0, tel.full_well_e, tel.adc_bits, 1)
    _, c = _core.digital_counts(mean, var, 54321, 0, tel.full_well_e, tel.adc_bits, 1)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert not np.array_equal(a, stored)
    # Same expected signal, same noise model: per-curve means of fresh minus
    # stored are zero within five standard errors (+1 count for rounding).
    diff = a.astype(np.float64) - stored
    stderr = diff.std(axis=1) / np.sqrt(diff.shape[1])
    assert np.all(np.abs(diff.mean(axis=1)) < 5.0 * stderr + 1.0)


def test_augmented_training_is_repeatable(small: dict[str, Any], tmp_path: Path) -> None:
    hyper = Hyper(max_epochs=2, patience=2, batch_size=16, time_reversal=0.5, fresh_noise=True)
    runs = [
        train(small["data"], tmp_path / f"r{i}.keras", arch="rsolc", seed=4, hyper=hyper)
        for i in range(2)
    ]
    assert runs[0].history == runs[1].history
    meta = json.loads(sidecar_path(tmp_path / "r0.keras").read_text(encoding="utf-8"))
    assert meta["hyper"]["time_reversal"] == 0.5 and meta["hyper"]["fresh_noise"] is True
    other = train(
        small["data"],
        tmp_path / "r2.keras",
        arch="rsolc",
        seed=4,
        hyper=Hyper(max_epochs=2, patience=2, batch_size=16),
    )
    assert other.history != runs[0].history


def test_time_symmetric_model_averages_a_curve_and_its_reversal(
    small: dict[str, Any], tmp_path: Path
) -> None:
    from rsolc.ml.classifier import mirrored_labels

    model = tmp_path / "sym.keras"
    hyper = Hyper(max_epochs=2, patience=2, batch_size=16, time_reversal=0.5, lr_patience=1)
    train(small["data"], model, arch="rsolc", seed=6, hyper=hyper)
    export_model(model)
    clf = load_classifier(model)
    assert clf.time_symmetric and not load_classifier(small["model"]).time_symmetric
    data = read_dataset(small["data"])
    idx = np.arange(12)
    x = prepare(
        data["counts"][idx].astype(np.float64),
        clf.preprocessing,
        clf.preprocessing.dataset_series(data, idx),
    )
    # The network itself still matches Keras to 1e-5.
    keras_p = np.asarray(load_keras(model)(x, training=False))
    np.testing.assert_allclose(clf.forward(x), keras_p, atol=1e-5, rtol=0)
    mirror = mirrored_labels(clf.class_names)
    p = clf.probabilities(x)
    back = clf.forward(x[:, ::-1, :])[:, mirror]
    np.testing.assert_allclose(p, 0.5 * (clf.forward(x) + back), atol=1e-12)
    # Invariant: a curve played backwards gets its mirror's probabilities.
    np.testing.assert_allclose(clf.probabilities(x[:, ::-1, :]), p[:, mirror], atol=1e-12)
    assert not np.allclose(clf.forward(x), back, atol=1e-6)  # the two directions differ


def test_learning_rate_schedule_only_halves(small: dict[str, Any], tmp_path: Path) -> None:
    hyper = Hyper(max_epochs=5, patience=5, batch_size=16, learning_rate=3e-3, lr_patience=1)
    res = train(small["data"], tmp_path / "lr.keras", arch="rsolc", seed=2, hyper=hyper)
    rates = np.array(res.history["learning_rate"])
    assert rates.size == res.epochs and rates[0] == pytest.approx(3e-3)
    steps = np.log(rates[1:] / rates[:-1]) / np.log(0.5)
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-5)  # whole halvings
    assert np.all(steps >= -1e-6) and rates.min() >= 3e-3 / 64 * (1 - 1e-6)
    # Halved exactly after an epoch that did not beat the best validation
    # loss by 1e-4 (Keras's min_delta), i.e. patience 1.
    val, best = np.array(res.history["val_loss"]), np.inf
    for e in range(rates.size - 1):
        stalled = not val[e] < best - 1e-4
        best = best if stalled else val[e]
        assert (rates[e + 1] < rates[e]) == stalled, (e, val, rates)


def test_default_hyperparameters_per_architecture() -> None:
    from rsolc.ml.architectures import default_hyper

    paper, ours = default_hyper("paper"), default_hyper("rsolc")
    # The paper's network trains exactly as Sect. 6.3.1: no augmentation.
    assert (paper.time_reversal, paper.fresh_noise) == (0.0, False)
    assert (ours.time_reversal, ours.fresh_noise) == (0.5, True)
    assert (paper.patience, paper.lr_patience) == (45, 0) and paper.batch_size == 32
    # rsolc: halve the rate after 6 stalled epochs, stop after 20.
    assert (ours.patience, ours.lr_patience) == (20, 6)


def test_fresh_noise_without_stored_series_is_one_line_exit_2(
    small: dict[str, Any], tmp_path: Path
) -> None:
    import shutil

    import h5py

    data = tmp_path / "noseries.h5"
    shutil.copy(small["data"], data)
    with h5py.File(data, "a") as f:
        del f["series/electrons"]
    out = tmp_path / "m.keras"
    res = run("train", str(data), "--arch", "rsolc", "-o", str(out), "-q")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "fresh noise needs" in lines[0], res.stderr
    assert not list(tmp_path.glob("m.keras*"))


def test_too_few_curves_to_train_is_one_line_before_tensorflow(tmp_path: Path) -> None:
    from .test_recording import write_fake_dataset

    # 8 curves: 7 in the training split, none of them a 10 % validation share.
    data = write_fake_dataset(tmp_path / "small.h5", n=8, n_t=50)
    with pytest.raises(InputError, match="too few curves to train") as err:
        train(data, tmp_path / "m.keras", arch="paper", seed=0)
    assert "\n" not in str(err.value)
    assert not (tmp_path / "m.keras").exists()
