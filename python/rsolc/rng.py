"""The project's one random-number scheme (docs/physics.md §6).

Every random draw is keyed by ``(seed, curve_index)``: the noise in the
C++ engine by a counter-based SplitMix64 generator on that key, parameter
draws in Python by :func:`generator` on the same key plus a named stream.
Nothing depends on the number of workers or the order of work.
"""

from __future__ import annotations

import contextlib
import zlib
from collections.abc import Iterator

import numpy as np


def stream_id(name: str) -> int:
    """A stable integer for a stream name (CRC-32 of its UTF-8 bytes)."""
    return zlib.crc32(name.encode("utf-8"))


def generator(seed: int, curve_index: int, stream: str) -> np.random.Generator:
    """The NumPy generator for one curve and one purpose.

    Parameters
    ----------
    seed : int
        The run's seed (>= 0).
    curve_index : int
        The curve's index in its dataset (>= 0).
    stream : str
        What is drawn, e.g. ``"maneuver"`` or ``"orientation"``; different
        streams of one curve are independent.

    Returns
    -------
    numpy.random.Generator
        A PCG64 generator seeded by ``SeedSequence([seed, curve_index, stream_id(stream)])``.
    """
    if seed < 0 or curve_index < 0:
        msg = f"seed and curve_index must be >= 0, got {seed}, {curve_index}"
        raise ValueError(msg)
    sequence = np.random.SeedSequence([seed, curve_index, stream_id(stream)])
    return np.random.Generator(np.random.PCG64(sequence))


@contextlib.contextmanager
def seeded_global_numpy(seed: int, curve_index: int, stream: str) -> Iterator[None]:
    """Seed NumPy's legacy global generator for code that only uses it.

    PySwarms draws from ``np.random`` directly; inside this block it is
    seeded from the same ``(seed, index, stream)`` key as everything else,
    and the caller's global state is restored afterwards.
    """
    state = np.random.get_state()  # noqa: NPY002 - PySwarms only reads the global generator
    np.random.seed(int(generator(seed, curve_index, stream).integers(2**32)))  # noqa: NPY002
    try:
        yield
    finally:
        np.random.set_state(state)  # noqa: NPY002
