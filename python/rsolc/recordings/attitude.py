"""A recording's attitude in its metadata: the maneuver, the axis and the initial
orientation, under the keys rsolc writes them (docs/formats.md).

:func:`attitude_metadata` lays out a simulated curve's attitude
(rsolc.dataset.store), :func:`recording_attitude` reads it back (``--attitude
metadata``), and rsolc.recordings.problem writes a fit's under the same keys.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from rsolc.attitude.maneuvers import Maneuver
from rsolc.errors import InputError
from rsolc.recordings.layout import F64

#: The metadata keys of a recording's attitude, in the order rsolc writes them.
ATTITUDE_KEYS = ("maneuver", "axis", "initial_orientation")
#: The parameters a dataset stores of a curve's maneuver besides its ``kind``.
STORED_MANEUVER_PARAMETERS = ("omega0_deg_s", "half_life_s", "period_s", "alpha_deg_s2")
#: The parameters of a recording's ``maneuver`` besides its ``kind``.
MANEUVER_PARAMETERS = (*STORED_MANEUVER_PARAMETERS, "duration_s")


def attitude_metadata(stored: Callable[[str], Any], config: Any) -> dict[str, Any]:
    """The attitude entries of a simulated curve's recording metadata, as
    :func:`recording_attitude` reads them.

    Parameters
    ----------
    stored : callable
        The curve's value of a per-curve dataset field (``meta/<name>``: ``kind``,
        the maneuver parameters, ``axis``, ``initial_orientation``), as plain
        data; None where the dataset has no such field.
    config : dict or None
        The dataset's configuration; its ``duration_s`` is the maneuver's.

    Returns
    -------
    dict
        ``maneuver`` (``kind`` and the parameters stored, ``duration_s`` from the
        config), ``axis`` and ``initial_orientation``, in that order; each left
        out where the dataset holds none of it.
    """
    maneuver: dict[str, Any] = {}
    for key in ("kind", *STORED_MANEUVER_PARAMETERS):
        value = stored(key)
        if value is not None:
            maneuver[key] = value
    if maneuver and isinstance(config, dict) and "duration_s" in config:
        maneuver["duration_s"] = config["duration_s"]
    out: dict[str, Any] = {}
    if maneuver:
        out["maneuver"] = maneuver
    for key in ATTITUDE_KEYS[1:]:
        value = stored(key)
        if value is not None:
            out[key] = value
    return out


def recording_attitude(meta: Any) -> tuple[Maneuver, F64, F64]:
    """The maneuver, axis and initial orientation a recording's metadata carries
    (``maneuver``, ``axis``, ``initial_orientation``, as rsolc writes them)."""
    meta = meta if isinstance(meta, dict) else {}
    missing = [k for k in ATTITUDE_KEYS if k not in meta]
    if missing:
        raise InputError(
            f"--attitude metadata: the recording's metadata has no {', '.join(missing)}; "
            "use --attitude fit"
        )
    m = meta["maneuver"]
    if not isinstance(m, dict) or not isinstance(m.get("kind"), str):
        raise InputError("--attitude metadata: the metadata's maneuver has no kind")
    try:
        maneuver = Maneuver(m["kind"], **{k: float(m[k]) for k in MANEUVER_PARAMETERS if k in m})
        axis = np.asarray(meta["axis"], dtype=np.float64).reshape(3)
        initial = np.asarray(meta["initial_orientation"], dtype=np.float64).reshape(3, 3)
    except (TypeError, ValueError) as exc:
        raise InputError(
            f"--attitude metadata: the metadata's attitude is not usable: {exc}"
        ) from None
    if not (np.all(np.isfinite(axis)) and np.linalg.norm(axis) > 0):
        raise InputError(f"--attitude metadata: axis {axis.tolist()} is not a direction")
    if not np.allclose(initial @ initial.T, np.eye(3), atol=1e-6):
        raise InputError("--attitude metadata: initial_orientation is not a rotation matrix")
    return maneuver, axis, initial


__all__ = [
    "ATTITUDE_KEYS",
    "MANEUVER_PARAMETERS",
    "attitude_metadata",
    "recording_attitude",
]
