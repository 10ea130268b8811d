"""The project's one random-number scheme (docs/physics.md §6).

Every random draw is keyed by ``(seed, curve_index)``: the noise in the
C++ engine by a counter-based SplitMix64 generator on that key, parameter
draws in Python by :func:`generator` on the same key plus a named stream.
Nothing depends on the number of workers or the order of work.
"""

from __future__ import annotations

import zlib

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
