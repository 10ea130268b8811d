"""Keras classifiers without TensorFlow: export once, predict in C++.

A trained ``keras.Sequential`` (or a Functional model that is one chain of
layers) becomes a list of layer dicts: ``{"type": <Keras class name>,
<config values>..., <weight name>: float64 array}``. :func:`save_exported`
stores that list as one ``.npz`` file (the arrays, plus a JSON string for the
configuration); :func:`load_exported` reads it back without executing code,
and :class:`ExportedModel` runs the forward pass in ``rsolc._core``. Only
:func:`export_keras` needs Keras, and it imports it when called, so
predicting never pays TensorFlow's import.

Supported layers (channels_last, inference): InputLayer, Conv1D, Dense,
BatchNormalization, Activation, ReLU, LeakyReLU, Softmax, MaxPooling1D,
AveragePooling1D, GlobalAveragePooling1D, GlobalMaxPooling1D, Flatten and
the layers that are the identity at inference (Dropout, SpatialDropout1D,
GaussianDropout, GaussianNoise, ActivityRegularization).
"""

from __future__ import annotations

import importlib
import json
import math
import tokenize
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc import _core
from rsolc.errors import InputError
from rsolc.fileio import atomic_output
from rsolc.reading import LIMITS, parse_json, regular_file

FORMAT = "rsolc-nn"
VERSION = 1

WEIGHT_NAMES = ("kernel", "bias", "gamma", "beta", "moving_mean", "moving_variance")
_INT_KEYS = (
    "filters",
    "units",
    "kernel_size",
    "strides",
    "dilation_rate",
    "pool_size",
    "groups",
    "axis",
)
_STR_KEYS = ("type", "name", "padding", "activation", "data_format")
_BOOL_KEYS = ("use_bias", "keepdims", "center", "scale")
_FLOAT_KEYS = ("epsilon", "negative_slope", "threshold", "max_value")

_IDENTITY = (
    "Dropout",
    "SpatialDropout1D",
    "GaussianDropout",
    "GaussianNoise",
    "ActivityRegularization",
)
# Per Keras class: the configuration keys exported and the weights it may have.
_LAYERS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "InputLayer": (("batch_shape",), ()),
    "Conv1D": (
        (
            "filters",
            "kernel_size",
            "strides",
            "padding",
            "dilation_rate",
            "groups",
            "data_format",
            "activation",
            "use_bias",
        ),
        ("kernel", "bias"),
    ),
    "Dense": (("units", "activation", "use_bias"), ("kernel", "bias")),
    "BatchNormalization": (
        ("axis", "epsilon", "center", "scale"),
        ("gamma", "beta", "moving_mean", "moving_variance"),
    ),
    "Activation": (("activation",), ()),
    "ReLU": (("max_value", "negative_slope", "threshold"), ()),
    "LeakyReLU": (("negative_slope",), ()),
    "Softmax": (("axis",), ()),
    "MaxPooling1D": (("pool_size", "strides", "padding", "data_format"), ()),
    "AveragePooling1D": (("pool_size", "strides", "padding", "data_format"), ()),
    "GlobalAveragePooling1D": (("keepdims", "data_format"), ()),
    "GlobalMaxPooling1D": (("keepdims", "data_format"), ()),
    "Flatten": (("data_format",), ()),
    **{name: ((), ()) for name in _IDENTITY},
}
# Keras's aliases for the same classes.
_ALIASES = {
    "Convolution1D": "Conv1D",
    "MaxPool1D": "MaxPooling1D",
    "AvgPool1D": "AveragePooling1D",
    "GlobalAvgPool1D": "GlobalAveragePooling1D",
    "GlobalMaxPool1D": "GlobalMaxPooling1D",
}

Layers = list[dict[str, Any]]
# What reading a damaged or foreign file can raise.
_READ_ERRORS = (
    OSError,
    ValueError,
    EOFError,
    KeyError,
    NotImplementedError,
    zipfile.BadZipFile,
    zlib.error,
    SyntaxError,  # numpy parses a damaged .npy header
    tokenize.TokenError,
    RuntimeError,  # an encrypted member
)


# ---- exporting from Keras ---------------------------------------------------


def export_keras(model: Any) -> Layers:
    """The layer dicts of a built Keras model.

    Parameters
    ----------
    model : keras.Sequential or keras.Model
        A Sequential model, or a Functional model whose layers form one chain
        from its single input to its single output; nested models of either
        kind are inlined.

    Returns
    -------
    list of dict
        An ``InputLayer`` entry with ``batch_shape`` (None, T, C) first,
        then one dict per layer.

    Raises
    ------
    InputError
        For another kind of model, a layer or option that is not supported,
        or weights that do not fit.
    """
    keras = importlib.import_module("keras")
    if not isinstance(model, keras.Model):
        raise InputError(f"expected a keras.Model, got {type(model).__name__}")
    if not model.built:
        raise InputError("the model is not built; give it a keras.Input or call it once")
    chain = _chain(model, keras)
    layers: Layers = [{"type": "InputLayer", "name": "input", "batch_shape": _input_shape(model)}]
    for layer in chain:
        layers.append(_export_layer(layer, len(layers)))
    _check_network(layers)
    return layers


def _input_shape(model: Any) -> list[int | None]:
    try:
        shape = tuple(model.input_shape)
    except (AttributeError, ValueError, TypeError) as error:
        raise InputError(f"the model has no single input shape: {error}") from None
    if len(shape) != 3 or not all(d is None or isinstance(d, int) for d in shape):
        raise InputError(f"the model's input must be (batch, time, channels), got {shape}")
    return [None, shape[1], shape[2]]


def _is_functional(model: Any) -> bool:
    return any(c.__name__ == "Functional" for c in type(model).__mro__)


def _chain(model: Any, keras: Any) -> list[Any]:
    """The layers from input to output, InputLayers dropped, nested models inlined."""
    if isinstance(model, keras.Sequential):
        layers = list(model.layers)
    elif _is_functional(model):
        layers = _functional_chain(model, keras)
    else:
        raise InputError(
            f"model {model.name!r} ({type(model).__name__}) is a subclassed model; only "
            "keras.Sequential and Functional models that are one chain of layers can be exported"
        )
    out: list[Any] = []
    for layer in layers:
        if isinstance(layer, keras.layers.InputLayer):
            continue
        if isinstance(layer, keras.Model):
            out.extend(_chain(layer, keras))
        else:
            out.append(layer)
    return out


def _functional_chain(model: Any, keras: Any) -> list[Any]:
    if len(model.inputs) != 1 or len(model.outputs) != 1:
        raise InputError(
            f"model {model.name!r} has {len(model.inputs)} inputs and {len(model.outputs)} "
            "outputs; only a chain from one input to one output can be exported"
        )
    chain = []
    tensor = model.outputs[0]
    while tensor is not model.inputs[0]:
        history = getattr(tensor, "_keras_history", None)
        if history is None:
            raise InputError(f"model {model.name!r}: cannot trace its graph")
        op = history.operation
        if isinstance(op, keras.layers.InputLayer):
            break
        if not isinstance(op, keras.layers.Layer):
            raise InputError(
                f"model {model.name!r}: {type(op).__name__} {op.name!r} is an operation, not a "
                "layer; only a chain of layers can be exported"
            )
        inputs = list(op._inbound_nodes[history.node_index].input_tensors)
        if len(inputs) != 1:
            raise InputError(
                f"model {model.name!r}: layer {op.name!r} ({type(op).__name__}) takes "
                f"{len(inputs)} inputs; only a chain of layers can be exported"
            )
        chain.append(op)
        tensor = inputs[0]
    chain.reverse()
    return chain


def _scalar(value: Any) -> Any:
    """Keras's 1-tuples and numpy scalars as plain JSON values."""
    if isinstance(value, (list, tuple)) and len(value) == 1:
        value = value[0]
    if isinstance(value, np.generic):
        value = value.item()
    return value


def _export_layer(layer: Any, index: int) -> dict[str, Any]:
    cls = type(layer).__name__
    kind = _ALIASES.get(cls, cls)
    where = f"layer {index} ({cls} {layer.name!r})"
    if kind not in _LAYERS:
        raise InputError(f"{where}: unsupported layer type (supported: {', '.join(_LAYERS)})")
    if getattr(getattr(layer, "dtype_policy", None), "quantization_mode", None):
        raise InputError(f"{where}: quantized layers are not supported")
    if getattr(layer, "lora_enabled", False):
        raise InputError(f"{where}: LoRA layers are not supported; merge the LoRA weights first")
    keys, weight_names = _LAYERS[kind]
    config = layer.get_config()
    entry: dict[str, Any] = {"type": kind, "name": str(layer.name)}
    for key in keys:
        # Keras 2 called LeakyReLU's negative_slope alpha.
        source = "alpha" if kind == "LeakyReLU" and key not in config else key
        value = _scalar(config.get(source))
        if value is not None or key == "max_value":
            entry[key] = value
    if "activation" in entry and not isinstance(entry["activation"], str):
        raise InputError(f"{where}: activation {entry['activation']!r} is not a built-in name")
    values = layer.get_weights()
    variables = layer.weights
    if len(values) != len(variables):
        raise InputError(f"{where}: cannot match its weights to their names")
    for variable, value in zip(variables, values, strict=True):
        name = str(variable.name).split("/")[-1].split(":")[0]
        if name not in weight_names:
            expected = ", ".join(weight_names) or "none"
            raise InputError(f"{where}: unexpected weight {name!r} (expected: {expected})")
        entry[name] = np.array(value, dtype=np.float64)
    _check_entry(entry, where)
    return entry


# ---- checking ---------------------------------------------------------------


def _type_name(value: Any) -> str:
    return type(value).__name__


def _check_entry(entry: Any, where: str) -> None:
    """Types and keys of one layer dict (arrays included)."""
    if not isinstance(entry, dict):
        raise InputError(f"{where} must be a dict, got {_type_name(entry)}")
    kind = entry.get("type")
    if not isinstance(kind, str):
        raise InputError(f"{where}: 'type' must be a str (the Keras class name)")
    if kind not in _LAYERS:
        raise InputError(
            f"{where}: unsupported layer type {kind!r} (supported: {', '.join(_LAYERS)})"
        )
    keys, weight_names = _LAYERS[kind]
    for key, value in entry.items():
        if key in weight_names:
            if not (isinstance(value, np.ndarray) and value.dtype == np.float64):
                raise InputError(f"{where}: {key!r} must be a float64 array")
            if value.ndim not in (1, 2, 3):
                raise InputError(f"{where}: {key!r} must be 1-, 2- or 3-D, got {value.shape}")
        elif key not in keys and key not in ("type", "name"):
            raise InputError(f"{where}: unknown key {key!r} for {kind}")
        else:
            expected = _expected(key, value)
            if expected:
                raise InputError(f"{where}: {key!r} must be {expected}, got {value!r}")


def _expected(key: str, value: Any) -> str | None:
    """What a configuration value should be, or None if it is fine."""
    if key == "batch_shape":
        ok = (
            isinstance(value, (list, tuple))
            and len(value) == 3
            and all(d is None or (type(d) is int and d > 0) for d in value)
        )
        return None if ok else "[None, time, channels]"
    if key in _INT_KEYS:
        return None if type(value) is int else "an int"
    if key in _STR_KEYS:
        return None if isinstance(value, str) else "a str"
    if key in _BOOL_KEYS:
        return None if isinstance(value, bool) else "a bool"
    if key in _FLOAT_KEYS:
        if value is None and key == "max_value":
            return None
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        return None if number else "a number"
    return "absent"


def _check_network(layers: Layers, path: str | Path | None = None) -> None:
    """Shapes and values, as the C++ engine checks them."""
    try:
        _core.NNModel(layers)
    except (ValueError, TypeError) as error:
        raise InputError(f"bad network: {error}", path=path) from None


# ---- the file ---------------------------------------------------------------


def save_exported(layers: Layers, path: str | Path) -> None:
    """Write layer dicts to one ``.npz`` file (atomically).

    The file holds ``spec``, a JSON string ``{"format": "rsolc-nn",
    "version": 1, "layers": [...]}`` whose layers list their configuration and
    weight names, and one float64 array ``layer<i>.<weight>`` per weight.
    """
    if not isinstance(layers, list) or not layers:
        raise InputError("layers must be a non-empty list of dicts")
    arrays: dict[str, Any] = {}
    specs = []
    for i, entry in enumerate(layers):
        _check_entry(entry, f"layers[{i}]")
        spec: dict[str, Any] = {}
        weights = []
        for key, value in entry.items():
            if isinstance(value, np.ndarray):
                arrays[f"layer{i}.{key}"] = value
                weights.append(key)
            else:
                spec[key] = value
        spec["weights"] = weights
        specs.append(spec)
    _check_network(layers)
    text = json.dumps({"format": FORMAT, "version": VERSION, "layers": specs})
    with atomic_output(path) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(f, allow_pickle=False, spec=np.array(text), **arrays)


#: Most members (arrays) in a network file.
MAX_MEMBERS = 1000
#: Most bytes the arrays of a network file may declare, in all: the smaller
#: of this and :data:`MAX_EXPANSION` times the file's size (plus 1 MiB).
MAX_ARRAY_BYTES = 256 << 20
#: Float weights compress less than 2x; 32x leaves room for sparse ones.
MAX_EXPANSION = 32


def _member_bytes(archive: zipfile.ZipFile, info: zipfile.ZipInfo) -> int:
    """The bytes an ``.npy`` member declares (from its header, nothing else read);
    refused unless that is exactly what the member holds. A member that is
    not an array counts its size."""
    fmt = np.lib.format
    with archive.open(info) as fp:
        if fp.read(len(fmt.MAGIC_PREFIX)) != fmt.MAGIC_PREFIX:
            return info.file_size  # not an array: refused by name once read
        fp.seek(0)
        version = fmt.read_magic(fp)
        if version == (1, 0):
            shape, _, dtype = fmt.read_array_header_1_0(fp)
        elif version == (2, 0):
            shape, _, dtype = fmt.read_array_header_2_0(fp)
        else:
            raise ValueError(f"{info.filename}: unsupported .npy version {version}")
        header = fp.tell()
    if dtype.hasobject or dtype.itemsize == 0:
        raise ValueError(f"{info.filename}: arrays of {dtype} are not accepted")
    declared = math.prod(shape) * dtype.itemsize
    if declared + header != info.file_size:
        raise ValueError(
            f"{info.filename}: its header declares {declared} bytes of data "
            f"(shape {shape}), the member holds {info.file_size - header}"
        )
    return declared


def _check_npz_sizes(path: Path) -> None:
    """Refuse, before anything is allocated, a file whose arrays declare more
    bytes than the cap (a small file of compressed zeros can declare
    gigabytes) or whose headers disagree with their members' sizes."""
    size = regular_file(path, what="network file", limit=LIMITS["npz"])
    cap = min(MAX_ARRAY_BYTES, MAX_EXPANSION * size + (1 << 20))
    with open(path, "rb") as f:
        if f.read(len(np.lib.format.MAGIC_PREFIX)) == np.lib.format.MAGIC_PREFIX:
            raise InputError("not an rsolc network file (.npz): a single .npy array", path=path)
    try:
        with zipfile.ZipFile(path) as archive:
            members = archive.infolist()
            if len(members) > MAX_MEMBERS:
                raise ValueError(f"{len(members)} members (at most {MAX_MEMBERS})")
            if sum(m.file_size for m in members) > cap:
                raise ValueError(f"its arrays declare more than {cap} bytes")
            for info in members:
                _member_bytes(archive, info)
    except _READ_ERRORS as error:
        raise InputError(f"not a readable rsolc network file (.npz): {error}", path=path) from None


def _read_npz(path: Path) -> dict[str, NDArray[Any]]:
    """Every array of an ``.npz`` file, by name; nothing in it is executed."""
    _check_npz_sizes(path)
    try:
        # Opened here so that it is closed even when np.load fails on a
        # damaged zip; allow_pickle=False: object arrays are refused, not run.
        with open(path, "rb") as f:
            data = np.load(f, allow_pickle=False)
            if not isinstance(data, np.lib.npyio.NpzFile):
                raise InputError("not an rsolc network file (.npz)", path=path)
            with data:
                arrays = {name: data[name] for name in data.files}
    except InputError:
        raise
    except _READ_ERRORS as error:
        raise InputError(f"not a readable rsolc network file (.npz): {error}", path=path) from None
    for name, value in arrays.items():
        if not isinstance(value, np.ndarray):  # NpzFile gives other members as bytes
            raise InputError(f"not an rsolc network file: {name!r} is not an array", path=path)
    return arrays


def _read_spec(arrays: dict[str, NDArray[Any]], path: Path) -> list[Any]:
    """The checked ``spec`` (popped from ``arrays``): its list of layer entries."""
    spec_array = arrays.pop("spec", None)
    if spec_array is None or spec_array.shape != () or spec_array.dtype.kind != "U":
        raise InputError("not an rsolc network file: no 'spec' string", path=path)
    try:
        spec = parse_json(str(spec_array[()]))
    except InputError as error:
        message = error.message.removeprefix("invalid JSON: ")
        raise InputError(f"'spec' is not valid JSON: {message}", path=path) from None
    if not isinstance(spec, dict) or spec.get("format") != FORMAT:
        raise InputError(f"not an rsolc network file: 'format' is not {FORMAT!r}", path=path)
    if spec.get("version") != VERSION:
        raise InputError(
            f"unsupported version {spec.get('version')!r} (this rsolc reads {VERSION})", path=path
        )
    if set(spec) != {"format", "version", "layers"}:
        extra = sorted(set(spec) - {"format", "version", "layers"})
        raise InputError(f"unexpected keys in 'spec': {extra}", path=path)
    entries = spec["layers"]
    if not isinstance(entries, list) or not entries:
        raise InputError("'layers' must be a non-empty list", path=path)
    return entries


def _read_layer(i: int, item: Any, arrays: dict[str, NDArray[Any]], path: Path) -> dict[str, Any]:
    """Layer ``i`` of the spec with its weights (popped from ``arrays``), checked."""
    where = f"layers[{i}]"
    if not isinstance(item, dict):
        raise InputError(f"{where} must be an object", path=path)
    entry = dict(item)
    names = entry.pop("weights", None)
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise InputError(f"{where}: 'weights' must be a list of names", path=path)
    if len(set(names)) != len(names):
        raise InputError(f"{where}: 'weights' repeats a name", path=path)
    for name in names:
        if name not in WEIGHT_NAMES:
            raise InputError(f"{where}: unknown weight {name!r}", path=path)
        key = f"layer{i}.{name}"
        if key not in arrays:
            raise InputError(f"{where}: array {key!r} is missing", path=path)
        value = arrays.pop(key)
        if value.dtype != np.float64:
            raise InputError(f"{where}: {key!r} must be float64, got {value.dtype}", path=path)
        entry[name] = value
    try:
        _check_entry(entry, where)
    except InputError as error:
        raise InputError(error.message, path=path) from None
    return entry


def load_exported(path: str | Path) -> Layers:
    """Read a file written by :func:`save_exported`; never executes code.

    Raises
    ------
    InputError
        If the file is missing, not such a file, or any entry has a wrong
        type, key or shape; the message names it.
    """
    path = Path(path)
    if not path.exists():
        raise InputError("no such file", path=path)
    arrays = _read_npz(path)
    entries = _read_spec(arrays, path)
    layers: Layers = [_read_layer(i, item, arrays, path) for i, item in enumerate(entries)]
    if arrays:
        raise InputError(f"arrays that no layer names: {sorted(arrays)}", path=path)
    _check_network(layers, path)
    return layers


# ---- predicting -------------------------------------------------------------


class ExportedModel:
    """An exported network, built once in C++; ``predict`` like Keras.

    Parameters
    ----------
    layers : list of dict
        As :func:`export_keras` or :func:`load_exported` return them.
    """

    def __init__(self, layers: Layers) -> None:
        for i, entry in enumerate(layers):
            _check_entry(entry, f"layers[{i}]")
        try:
            self._model = _core.NNModel(layers)
        except (ValueError, TypeError) as error:
            raise InputError(f"bad network: {error}") from None
        self.layers = layers

    @classmethod
    def load(cls, path: str | Path) -> ExportedModel:
        """Load a file written by :func:`save_exported`."""
        return cls(load_exported(path))

    @classmethod
    def from_keras(cls, model: Any) -> ExportedModel:
        """Export a Keras model (needs Keras)."""
        return cls(export_keras(model))

    def save(self, path: str | Path) -> None:
        """Write the network with :func:`save_exported`."""
        save_exported(self.layers, path)

    @property
    def input_shape(self) -> tuple[int | None, int | None]:
        """(time, channels) per sample; None where any is accepted."""
        return self._model.input_shape

    def output_size(self, time: int, channels: int) -> int:
        """Outputs per sample (classes) for inputs of shape (time, channels).

        Raises
        ------
        InputError
            The network does not take inputs of that shape.
        """
        try:
            return int(self._model.output_size(time, channels))
        except ValueError as error:
            raise InputError(
                f"the network does not take ({time}, {channels}) inputs: {error}"
            ) from None

    def predict(self, x: Any, *, threads: int = 0) -> NDArray[np.float64]:
        """The network's output for a batch.

        Parameters
        ----------
        x : array_like, shape (B, T, C), or (B, T) for a one-channel input
        threads : int
            Worker threads; 0 uses rsolc's default. Results do not depend on it.

        Returns
        -------
        ndarray of float64, shape (B, K)
        """
        a = np.asarray(x, dtype=np.float64)
        if a.ndim == 2 and self.input_shape[1] in (1, None):
            a = a[:, :, np.newaxis]
        if a.ndim != 3:
            raise InputError(f"x must have shape (batch, time, channels), got {a.shape}")
        try:
            return self._model.forward(np.ascontiguousarray(a), threads)
        except ValueError as error:
            raise InputError(str(error)) from None
