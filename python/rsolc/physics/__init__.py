"""Optional physics beyond the paper: the effect registry and one module per effect.

Each effect module registers its :class:`~rsolc.physics.registry.Effect` when
imported; this package imports them all, so ``known_effects()`` sees every
one. Effects so far: ``scintillation`` (noise stage), ``time_offset``
(geometry stage), ``twilight_sky`` (radiometry stage), ``earth_shadow``
(geometry stage), ``earthshine`` (reflectance stage), ``saturation`` (noise
stage), ``npa_tumbling`` (attitude stage), ``self_shadowing`` (reflectance
stage); docs/physics.md §12–19.
"""

from __future__ import annotations

from rsolc.physics import (
    earth_shadow,
    earthshine,
    npa_tumbling,
    saturation,
    scintillation,
    self_shadowing,
    time_offset,
    twilight_sky,
)
from rsolc.physics.registry import (
    STAGES,
    Effect,
    EffectSetting,
    Parameter,
    effects_from_json,
    effects_to_json,
    get_effect,
    known_effects,
    parse_effects,
    register,
    registered,
)

__all__ = [
    "STAGES",
    "Effect",
    "EffectSetting",
    "Parameter",
    "earth_shadow",
    "earthshine",
    "effects_from_json",
    "effects_to_json",
    "get_effect",
    "known_effects",
    "npa_tumbling",
    "parse_effects",
    "register",
    "registered",
    "saturation",
    "scintillation",
    "self_shadowing",
    "time_offset",
    "twilight_sky",
]
