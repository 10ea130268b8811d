"""The C++ forward pass of exported Keras classifiers (rsolc.ml.export)."""

from __future__ import annotations

import os
import zipfile
from pathlib import Path
from typing import Any

# Before TensorFlow is imported (by the keras fixture): no C++ info logs.
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")

import numpy as np
import pytest

from rsolc import _core
from rsolc.errors import InputError
from rsolc.ml.export import ExportedModel, export_keras, load_exported, save_exported

TOL = 1e-5  # absolute, on probabilities (Keras computes in float32)


@pytest.fixture(scope="module")
def keras() -> Any:
    return pytest.importorskip("keras")


def _float32_data(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    # Values that float32 holds exactly, so Keras and C++ see the same input.
    return rng.normal(size=shape).astype(np.float32)


def _train(keras: Any, model: Any, x: np.ndarray, steps: int = 2) -> None:
    """A few steps so that weights and BatchNormalization statistics move."""
    n_classes = model.output_shape[-1]
    y = keras.utils.to_categorical(np.arange(len(x)) % n_classes, n_classes)
    model.compile(optimizer=keras.optimizers.Adam(0.01), loss="categorical_crossentropy")
    for _ in range(steps):
        model.train_on_batch(x, y)


def _paper_cnn(keras: Any, time: int = 1200) -> Any:
    L = keras.layers
    blocks: list[Any] = []
    for filters, kernel in ((6, 5), (24, 10), (24, 10)):
        # momentum 0.5: two training steps give clearly non-trivial statistics.
        blocks += [L.Conv1D(filters, kernel), L.ReLU(), L.BatchNormalization(momentum=0.5)]
        blocks.append(L.MaxPooling1D(4))
    return keras.Sequential(
        [
            keras.Input((time, 1)),
            *blocks,
            L.Flatten(),
            L.Dense(120, activation="relu"),
            L.Dropout(0.5),
            L.Dense(120, activation="relu"),
            L.Dropout(0.5),
            L.Dense(4, activation="softmax"),
        ]
    )


@pytest.fixture(scope="module")
def paper(keras: Any) -> tuple[Any, np.ndarray]:
    keras.utils.set_random_seed(7)
    model = _paper_cnn(keras)
    rng = np.random.default_rng(7)
    _train(keras, model, _float32_data(rng, (32, 1200, 1)))
    return model, _float32_data(rng, (64, 1200, 1))


def _same_padding_gap(keras: Any) -> Any:
    L = keras.layers
    return keras.Sequential(
        [
            keras.Input((90, 2)),
            L.Conv1D(8, 4, padding="same", dilation_rate=2),
            L.BatchNormalization(momentum=0.5),
            L.Activation("relu"),
            L.AveragePooling1D(3, strides=2),
            L.Conv1D(5, 3, padding="same", activation="relu"),
            L.SpatialDropout1D(0.2),
            L.GlobalAveragePooling1D(),
            L.Dense(3, activation="softmax"),
        ]
    )


def _misc_layers(keras: Any) -> Any:
    L = keras.layers
    return keras.Sequential(
        [
            keras.Input((61, 1)),
            L.Conv1D(4, 3, strides=2, padding="same", activation="tanh"),
            L.MaxPooling1D(3, strides=2, padding="same"),
            L.Conv1D(6, 2, padding="causal", use_bias=False),
            L.LeakyReLU(0.2),
            L.BatchNormalization(momentum=0.5, center=False),
            L.GlobalMaxPooling1D(),
            L.Dense(5),
            L.ActivityRegularization(0.01),
            L.Softmax(),
        ]
    )


def _functional_chain(keras: Any) -> Any:
    L = keras.layers
    inputs = keras.Input((40, 3))
    x = L.Conv1D(4, 5, activation="relu")(inputs)
    x = keras.Sequential([L.BatchNormalization(momentum=0.5), L.MaxPooling1D(2)])(x)
    x = L.Flatten()(L.Dropout(0.1)(x))
    outputs = L.Dense(2, activation="softmax")(x)
    return keras.Model(inputs, outputs)


def test_paper_cnn_matches_keras_predict(paper: tuple[Any, np.ndarray]) -> None:
    model, x = paper
    layers = export_keras(model)
    bn = next(entry for entry in layers if entry["type"] == "BatchNormalization")
    assert np.abs(bn["moving_mean"]).max() > 1e-3  # trained, not the initial zeros
    assert np.abs(bn["moving_variance"] - 1).max() > 1e-3
    want = model.predict(x, verbose=0)
    got = ExportedModel(layers).predict(x)
    assert got.shape == (64, 4)
    np.testing.assert_allclose(got.sum(axis=1), 1.0, atol=1e-12)
    assert np.abs(got - want).max() < TOL
    # The one-call form gives the same numbers.
    assert np.array_equal(_core.nn_forward(layers, x.astype(np.float64)), got)


@pytest.mark.parametrize("build", [_same_padding_gap, _misc_layers, _functional_chain])
def test_other_layers_match_keras_predict(keras: Any, build: Any) -> None:
    keras.utils.set_random_seed(3)
    model = build(keras)
    rng = np.random.default_rng(3)
    shape = model.input_shape[1:]
    _train(keras, model, _float32_data(rng, (16, *shape)))
    x = _float32_data(rng, (20, *shape))
    want = model.predict(x, verbose=0)
    got = ExportedModel(export_keras(model)).predict(x)
    assert got.shape == want.shape
    assert np.abs(got - want).max() < TOL


def test_round_trip_gives_identical_predictions(
    paper: tuple[Any, np.ndarray], tmp_path: Path
) -> None:
    model, x = paper
    layers = export_keras(model)
    path = tmp_path / "cnn.npz"
    save_exported(layers, path)
    loaded = load_exported(path)
    assert [e["type"] for e in loaded] == [e["type"] for e in layers]
    for a, b in zip(layers, loaded, strict=True):
        assert a.keys() == b.keys()
        for key, value in a.items():
            if isinstance(value, np.ndarray):
                assert np.array_equal(value, b[key])
            else:
                assert value == b[key]
    direct = ExportedModel(layers).predict(x)
    again = ExportedModel.load(path)
    assert again.input_shape == (1200, 1)
    assert np.array_equal(again.predict(x), direct)
    # Thread count and a (B, T) input do not change the numbers.
    assert np.array_equal(again.predict(x[:, :, 0], threads=1), direct)
    assert np.array_equal(again.predict(x, threads=3), direct)


def test_export_rejects_what_it_cannot_run(keras: Any) -> None:
    L = keras.layers
    inputs = keras.Input((20, 1))
    a = L.Conv1D(2, 3, padding="same")(inputs)
    branched = keras.Model(inputs, L.Flatten()(L.Add()([a, L.Conv1D(2, 1)(inputs)])))
    with pytest.raises(InputError, match=r"Add.*2 inputs"):
        export_keras(branched)

    class Subclassed(keras.Model):
        def __init__(self) -> None:
            super().__init__()
            self.dense = L.Dense(2)

        def call(self, x: Any) -> Any:
            return self.dense(x)

    sub = Subclassed()
    sub(np.zeros((1, 3, 1), np.float32))
    with pytest.raises(InputError, match="subclassed"):
        export_keras(sub)
    unsupported = keras.Sequential([keras.Input((20, 1)), L.UpSampling1D(2), L.Flatten()])
    with pytest.raises(InputError, match=r"layer 1 .*UpSampling1D.*unsupported"):
        export_keras(unsupported)
    gelu = keras.Sequential([keras.Input((8, 1)), L.Flatten(), L.Dense(2, activation="gelu")])
    with pytest.raises(InputError, match=r"layer 2 .*unsupported activation 'gelu'"):
        export_keras(gelu)
    with pytest.raises(InputError, match=r"keras.Model"):
        export_keras(object())


# ---- without Keras ------------------------------------------------------------


def _small_layers(rng: np.random.Generator) -> list[dict[str, Any]]:
    return [
        {"type": "InputLayer", "batch_shape": [None, 30, 2]},
        {
            "type": "Conv1D",
            "name": "c",
            "kernel_size": 3,
            "filters": 4,
            "padding": "same",
            "activation": "relu",
            "kernel": rng.normal(size=(3, 2, 4)),
            "bias": rng.normal(size=4),
        },
        {
            "type": "BatchNormalization",
            "epsilon": 1e-3,
            "gamma": rng.normal(size=4),
            "beta": rng.normal(size=4),
            "moving_mean": rng.normal(size=4),
            "moving_variance": rng.uniform(0.5, 2, 4),
        },
        {"type": "MaxPooling1D", "pool_size": 3},
        {"type": "Flatten"},
        {
            "type": "Dense",
            "units": 3,
            "activation": "softmax",
            "kernel": rng.normal(size=(40, 3)),
            "bias": rng.normal(size=3),
        },
    ]


def test_core_model_is_thread_invariant_and_checks_shapes() -> None:
    rng = np.random.default_rng(1)
    layers = _small_layers(rng)
    model = _core.NNModel(layers)
    assert model.input_shape == (30, 2)
    assert model.num_layers == 6
    assert model.output_size(30, 2) == 3
    x = rng.normal(size=(25, 30, 2))
    one = model.forward(x, 1)
    assert np.array_equal(model.forward(x, 4), one)
    assert np.array_equal(_core.nn_forward(layers, x, 2), one)
    np.testing.assert_allclose(one.sum(axis=1), 1.0, atol=1e-12)
    with pytest.raises(ValueError, match=r"must have shape \(batch, 30, 2\), got \(batch, 31, 2\)"):
        model.forward(rng.normal(size=(2, 31, 2)))
    with pytest.raises(ValueError, match=r"x must have shape \(B, T, C\)"):
        model.forward(rng.normal(size=(2, 30)))
    bad = [dict(e) for e in layers]
    bad[5]["kernel"] = rng.normal(size=(41, 3))
    with pytest.raises(ValueError, match=r"layer 5 \(Dense\).*\(batch, 41\), got \(batch, 40\)"):
        _core.NNModel(bad)
    bad[5]["kernel"] = np.zeros((40, 3), np.float32)
    with pytest.raises(TypeError, match=r"layers\[5\]\['kernel'\] must have dtype float64"):
        _core.NNModel(bad)
    with pytest.raises(TypeError, match=r"layers\[1\]\['filters'\] must be an int"):
        _core.NNModel([layers[0], {**layers[1], "filters": 4.0}])


def _write_spec(path: Path, text: str, **arrays: np.ndarray) -> None:
    np.savez(path, spec=np.array(text), **arrays)


def test_bad_files_are_input_errors(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    good = tmp_path / "good.npz"
    save_exported(_small_layers(rng), good)
    assert len(load_exported(good)) == 6

    def fails(path: Path, match: str) -> None:
        with pytest.raises(InputError, match=match) as info:
            load_exported(path)
        assert info.value.path == str(path)

    fails(tmp_path / "missing.npz", "no such file")
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(rng.bytes(3000))
    fails(garbage, "not a readable rsolc network file")
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good.read_bytes()[:-200])
    fails(truncated, "not a readable rsolc network file")
    npy = tmp_path / "plain.npz"
    with open(npy, "wb") as f:
        np.save(f, np.zeros(3))
    fails(npy, "not an rsolc network file")
    # Pickled objects are refused, never unpickled.
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, spec=np.array([{"a": 1}], dtype=object))
    fails(pickled, "not a readable rsolc network file")
    # A zip member that is not an array.
    other_zip = tmp_path / "zip.npz"
    with zipfile.ZipFile(other_zip, "w") as z:
        z.writestr("spec.npy", b"not numpy")
    fails(other_zip, "'spec' is not an array")

    def spec(layers: list[dict[str, Any]], **top: Any) -> str:
        import json

        return json.dumps({"format": "rsolc-nn", "version": 1, "layers": layers, **top})

    kernel = {"layer0.kernel": np.ones((4, 2))}
    dense = {"type": "Flatten"}, {"type": "Dense", "weights": ["kernel"]}
    cases = [
        ("no_spec.npz", None, {"w": np.ones(2)}, "no 'spec' string"),
        ("json.npz", "{not json", {}, "not valid JSON"),
        ("format.npz", '{"format": "x", "version": 1, "layers": []}', {}, "'format'"),
        ("version.npz", '{"format": "rsolc-nn", "version": 9, "layers": []}', {}, "version 9"),
        ("empty.npz", spec([]), {}, "non-empty list"),
        ("extra_top.npz", spec([{"type": "Flatten"}], more=1), {}, "unexpected keys"),
        ("type.npz", spec([{"type": "LSTM", "weights": []}]), {}, r"layers\[0\].*'LSTM'"),
        (
            "key.npz",
            spec([{"type": "Flatten", "units": 3, "weights": []}]),
            {},
            r"layers\[0\]: unknown key 'units'",
        ),
        (
            "value.npz",
            spec(
                [
                    {"type": "MaxPooling1D", "pool_size": "4", "weights": []},
                    {"type": "Flatten", "weights": []},
                ]
            ),
            {},
            r"layers\[0\]: 'pool_size' must be an int",
        ),
        ("weights.npz", spec([{"type": "Flatten"}]), {}, r"layers\[0\]: 'weights' must be"),
        (
            "missing_array.npz",
            spec([{"type": "Dense", "weights": ["kernel"]}]),
            {},
            r"array 'layer0.kernel' is missing",
        ),
        (
            "float32.npz",
            spec([{"type": "Dense", "use_bias": False, "weights": ["kernel"]}]),
            {"layer0.kernel": np.ones((4, 2), np.float32)},
            "must be float64",
        ),
        (
            "unnamed.npz",
            spec([{"type": "Dense", "use_bias": False, "weights": ["kernel"]}]),
            {**kernel, "layer7.bias": np.ones(2)},
            "arrays that no layer names",
        ),
        (
            "shape.npz",
            spec(
                [
                    {"type": "InputLayer", "batch_shape": [None, 3, 1], "weights": []},
                    {**dense[0], "weights": []},
                    {**dense[1], "use_bias": False},
                ]
            ),
            {"layer2.kernel": np.ones((4, 2))},
            r"layer 2 \(Dense\).*\(batch, 4\), got \(batch, 3\)",
        ),
    ]
    for name, text, arrays, match in cases:
        path = tmp_path / name
        if text is None:
            np.savez(path, **arrays)
        else:
            _write_spec(path, text, **arrays)
        fails(path, match)


def test_predict_and_save_check_their_inputs(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    model = ExportedModel(_small_layers(rng))
    with pytest.raises(InputError, match=r"\(batch, 30, 2\)"):
        model.predict(np.zeros((3, 30, 1)))
    with pytest.raises(InputError, match="batch, time, channels"):
        model.predict(np.zeros(30))
    with pytest.raises(InputError, match="unknown key 'colour'"):
        ExportedModel([{"type": "Flatten", "colour": "red"}])
    with pytest.raises(InputError, match=r"layer 0 \(Conv1D\).*kernel is missing"):
        ExportedModel([{"type": "Conv1D"}, {"type": "Flatten"}])
    with pytest.raises(InputError, match="non-empty list"):
        save_exported([], tmp_path / "x.npz")
    assert not (tmp_path / "x.npz").exists()
