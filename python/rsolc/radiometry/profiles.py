"""Telescope and site profiles: plain TOML files validated key by key."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from rsolc import _core
from rsolc.config import Field, load_toml, require_table, validate_table
from rsolc.errors import InputError

# Every value has a physical lower and upper bound (docs/formats.md,
# "Profiles"): wide enough for any real instrument and site, narrow enough
# that no value reaches NaN or infinity in the signal chain (a 1e308 m
# aperture or a 1e-300 m Fried parameter is refused here, not simulated).
_TELESCOPE_FIELDS = (
    # From a 1 cm finder to beyond the 39 m ELT.
    Field("aperture_m", minimum=0.01, maximum=50.0, unit="m"),
    Field("focal_length_m", minimum=0.01, maximum=1000.0, unit="m"),
    # 0.1 um to 1 mm pixels.
    Field("pixel_pitch_m", minimum=1e-7, maximum=1e-3, unit="m"),
    Field("quantum_efficiency", minimum=0.0, maximum=1.0, exclusive_minimum=True),
    Field("optical_transmittance", minimum=0.0, maximum=1.0, exclusive_minimum=True),
    # The band: 100 nm (far UV) to 30 um (thermal infrared).
    Field("lambda_lo_m", minimum=1e-7, maximum=3e-5, unit="m"),
    Field("lambda_hi_m", minimum=1e-7, maximum=3e-5, unit="m"),
    # 1 us to one hour per frame.
    Field("integration_time_s", minimum=1e-6, maximum=3600.0, unit="s"),
    Field("dark_current_e_s", minimum=0.0, maximum=1e6, unit="e-/pixel/s"),
    Field("read_noise_e", minimum=0.0, maximum=1e4, unit="e- rms/pixel"),
    Field("binning", minimum=1.0, maximum=64.0),
    Field("full_well_e", minimum=1.0, maximum=1e9, unit="e-"),
    Field("adc_bits", kind=int, minimum=1, maximum=32),
    Field("transect_width_px", minimum=0.1, maximum=1e4, unit="pixels"),
)

_SITE_FIELDS = (
    Field("latitude_deg", minimum=-90.0, maximum=90.0, unit="deg"),
    Field("longitude_deg", minimum=-180.0, maximum=360.0, unit="deg"),
    Field("height_m", minimum=-500.0, maximum=9000.0, unit="m"),
    # Seeing from ~100" (1 mm) to the best space-like nights (r0 = 2 m).
    Field("r0_zenith_m", minimum=1e-3, maximum=2.0, unit="m"),
    Field("sky_brightness_mag_arcsec2", minimum=10.0, maximum=25.0, unit="mag/arcsec^2"),
    Field("zenith_transmittance", minimum=0.0, maximum=1.0, exclusive_minimum=True),
    # A blackbody Sun between 1000 K and 50000 K (nominal 5772 K).
    Field(
        "t_sun_k",
        minimum=1000.0,
        maximum=50000.0,
        unit="K",
        required=False,
        default=5772.0,
    ),
)


@dataclass(frozen=True)
class Telescope:
    """A telescope and camera (paper Appendix A). SI units."""

    name: str
    aperture_m: float
    focal_length_m: float
    pixel_pitch_m: float
    quantum_efficiency: float
    optical_transmittance: float
    lambda_lo_m: float
    lambda_hi_m: float
    integration_time_s: float
    dark_current_e_s: float
    read_noise_e: float
    binning: float
    full_well_e: float
    adc_bits: int
    transect_width_px: float

    def to_core(self) -> _core.Telescope:
        """The engine's struct, validated."""
        core = _core.Telescope()
        for key, value in asdict(self).items():
            if key != "name":
                setattr(core, key, value)
        core.validate()
        return core


@dataclass(frozen=True)
class Site:
    """An observing site and its sky (Appendix A.2–A.3)."""

    name: str
    latitude_deg: float
    longitude_deg: float
    height_m: float
    r0_zenith_m: float
    sky_brightness_mag_arcsec2: float
    zenith_transmittance: float
    t_sun_k: float = 5772.0

    def atmosphere(self) -> _core.Atmosphere:
        """The engine's atmosphere struct for this site."""
        core = _core.Atmosphere()
        core.r0_zenith_m = self.r0_zenith_m
        core.sky_brightness_mag_arcsec2 = self.sky_brightness_mag_arcsec2
        core.zenith_transmittance = self.zenith_transmittance
        core.t_sun_k = self.t_sun_k
        core.validate()
        return core


def load_telescope(path: str | Path) -> Telescope:
    """Read a ``[telescope]`` profile (see data/telescope.toml)."""
    p = Path(path)
    table = require_table(load_toml(p), "telescope", p)
    values = validate_table(table, "telescope", _TELESCOPE_FIELDS, p, allow_extra=("name",))
    if values["lambda_hi_m"] <= values["lambda_lo_m"]:
        raise InputError("must exceed telescope.lambda_lo_m", path=p, key="telescope.lambda_hi_m")
    return Telescope(name=str(values.pop("name", p.stem)), **values)


def load_site(path: str | Path) -> Site:
    """Read a ``[site]`` profile (see data/site_atlanta.toml)."""
    p = Path(path)
    table = require_table(load_toml(p), "site", p)
    values = validate_table(table, "site", _SITE_FIELDS, p, allow_extra=("name",))
    return Site(name=str(values.pop("name", p.stem)), **values)
