"""Names shared across rsolc, in a module light enough for any other to import."""

from __future__ import annotations

#: The four classes, in the paper's Fig. 12 order.
CLASS_NAMES: tuple[str, ...] = ("accelerating", "inactive", "stabilizing", "tumbling")

#: Per-sample geometry of a curve, from its pass.
GEOMETRY_SERIES: tuple[str, ...] = (
    "elevation_deg",
    "range_km",
    "phase_angle_deg",
    "sun_altitude_deg",
    "illumination",
    "angular_rate_deg_s",
)

#: Per-sample series stored for every simulated curve besides the counts (and
#: the visible-illuminated area per material, ``area_<material>``), in order.
SERIES: tuple[str, ...] = ("electrons", "variance", "snr", "magnitude", *GEOMETRY_SERIES)

#: Edges of the peak-SNR bins of the paper's Fig. 13a (lower inclusive).
SNR_BINS: tuple[float, ...] = (0.0, 15.0, 20.0, 25.0, 30.0, float("inf"))
#: Their labels in machine-readable output (evaluation JSON keys).
SNR_LABELS: tuple[str, ...] = ("<15", "15-20", "20-25", "25-30", ">=30")
#: Their labels in figures.
SNR_TITLES: tuple[str, ...] = ("< 15", "15–20", "20–25", "25–30", "≥ 30")
