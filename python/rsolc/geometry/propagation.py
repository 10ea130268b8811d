"""SGP4 propagation of a TLE history (each time from the TLE nearest in epoch)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.constants import (
    DAY_S,
    EARTH_RADIUS_KM,
    GM_EARTH_KM3_S2,
    JD_UNIX_EPOCH,
    OMEGA_EARTH_RAD_S,
)
from rsolc.geometry.tle import Tle, nearest

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

# --------------------------------------------------------------------------- propagation


def jd_fr(t_unix: F64) -> tuple[F64, F64]:
    day = np.floor(t_unix / DAY_S)
    return JD_UNIX_EPOCH + day, (t_unix - day * DAY_S) / DAY_S


class Propagator:
    """SGP4 for a list of TLEs, Satrec objects built on first use."""

    def __init__(self, tles: Sequence[Tle]) -> None:
        self.tles = tles
        self.epochs = np.array([t.epoch_unix for t in tles], dtype=np.float64)
        self._satrecs: dict[int, Any] = {}

    def satrec(self, i: int) -> Any:
        if i not in self._satrecs:
            self._satrecs[i] = self.tles[i].satrec()
        return self._satrecs[i]

    def teme(self, index: int, t_unix: F64) -> tuple[F64, NDArray[np.bool_]]:
        """TEME positions (n, 3) km from TLE ``index``, and which are valid."""
        jd, fr = jd_fr(t_unix)
        err, r, _ = self.satrec(index).sgp4_array(jd, fr)
        r = np.asarray(r, dtype=np.float64)
        ok = (np.asarray(err) == 0) & np.all(np.isfinite(r), axis=1)
        return r, ok

    def teme_nearest(self, t_unix: F64) -> tuple[F64, NDArray[np.bool_]]:
        """TEME positions, each time from the TLE with the nearest epoch."""
        idx, _ = nearest(self.epochs, t_unix)
        r = np.empty((t_unix.size, 3))
        ok = np.empty(t_unix.size, dtype=bool)
        cuts = np.concatenate([[0], np.flatnonzero(np.diff(idx)) + 1, [t_unix.size]])
        for a, b in itertools.pairwise(cuts.tolist()):
            r[a:b], ok[a:b] = self.teme(int(idx[a]), t_unix[a:b])
        return r, ok

    def max_angular_rate(self, site_height_km: float) -> float:
        """Upper bound (rad/s) on the satellite's apparent angular rate at a site."""
        worst = 0.0
        for i in range(len(self.tles)):
            sat = self.satrec(i)
            n = float(sat.no_kozai) / 60.0  # rad/s
            e = min(float(sat.ecco), 0.99)
            a = (GM_EARTH_KM3_S2 / n**2) ** (1.0 / 3.0)
            perigee = a * (1.0 - e)
            v_perigee = math.sqrt(GM_EARTH_KM3_S2 * (2.0 / perigee - 1.0 / a))
            v_rel = v_perigee + OMEGA_EARTH_RAD_S * a * (1.0 + e)  # Earth-fixed speed bound
            nearest_range = max(perigee - EARTH_RADIUS_KM - site_height_km - 25.0, 80.0)
            worst = max(worst, v_rel / nearest_range)
        return worst
