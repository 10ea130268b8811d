"""Telescope and site profiles: plain TOML files validated key by key."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from rsolc import _core
from rsolc.config import Field, load_toml, require_table, validate_table
from rsolc.errors import InputError

_TELESCOPE_FIELDS = (
    Field("aperture_m", minimum=0.0, exclusive_minimum=True, unit="m"),
    Field("focal_length_m", minimum=0.0, exclusive_minimum=True, unit="m"),
    Field("pixel_pitch_m", minimum=0.0, exclusive_minimum=True, unit="m"),
    Field("quantum_efficiency", minimum=0.0, maximum=1.0, exclusive_minimum=True),
    Field("optical_transmittance", minimum=0.0, maximum=1.0, exclusive_minimum=True),
    Field("lambda_lo_m", minimum=0.0, exclusive_minimum=True, unit="m"),
    Field("lambda_hi_m", minimum=0.0, exclusive_minimum=True, unit="m"),
    Field("integration_time_s", minimum=0.0, exclusive_minimum=True, unit="s"),
    Field("dark_current_e_s", minimum=0.0, unit="e-/pixel/s"),
    Field("read_noise_e", minimum=0.0, unit="e- rms/pixel"),
    Field("binning", minimum=1.0),
    Field("full_well_e", minimum=0.0, exclusive_minimum=True, unit="e-"),
    Field("adc_bits", kind=int, minimum=1, maximum=32),
    Field("transect_width_px", minimum=0.0, exclusive_minimum=True, unit="pixels"),
)

_SITE_FIELDS = (
    Field("latitude_deg", minimum=-90.0, maximum=90.0, unit="deg"),
    Field("longitude_deg", minimum=-180.0, maximum=360.0, unit="deg"),
    Field("height_m", minimum=-500.0, maximum=9000.0, unit="m"),
    Field("r0_zenith_m", minimum=0.0, exclusive_minimum=True, unit="m"),
    Field("sky_brightness_mag_arcsec2", minimum=10.0, maximum=25.0, unit="mag/arcsec^2"),
    Field("zenith_transmittance", minimum=0.0, maximum=1.0, exclusive_minimum=True),
    Field("t_sun_k", minimum=0.0, exclusive_minimum=True, unit="K", required=False, default=5772.0),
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
