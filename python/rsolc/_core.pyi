"""Type stubs for rsolc's private native engine (built from python/bindings)."""

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]

__version__: str

class InvalidArgument(ValueError): ...
class MeshError(ValueError): ...

def default_threads() -> int: ...

# attitude
def maneuver_rate_angle(
    kind: str,
    t: F64,
    omega0_rad_s: float,
    half_life_s: float = 0.0,
    period_s: float = 0.0,
    alpha_rad_s2: float = 0.0,
    duration_s: float = 0.0,
) -> tuple[F64, F64]: ...
def rodrigues(axis: F64, angle: F64) -> F64: ...
def rotate_to_mesh_frame(axis: F64, initial: F64, angle: F64, vectors: F64) -> F64: ...
def rotate_pairs_to_mesh_frame(
    axes: F64, initials: F64, angles: F64, a: F64, b: F64, threads: int = 0
) -> tuple[F64, F64]: ...

# brdf
def fresnel_reflectance(cos_beta: F64, n: float, k: float) -> F64: ...
def beard_maxwell(params: F64, normals: F64, sun: F64, observer: F64, threads: int = 0) -> F64: ...
def brdf_residual(
    params: F64,
    sun: F64,
    observer: F64,
    measured: F64,
    weights: F64 | None = None,
    log_space: bool = False,
    threads: int = 0,
) -> F64: ...

# light-curve kernel
def reflected_intensity(
    normals: F64,
    areas: F64,
    material_index: NDArray[np.int32],
    materials: F64,
    sun: F64,
    observer: F64,
    threads: int = 0,
    merge_parallel: bool = True,
    visibility: NDArray[np.uint8] | None = None,
    grid_n: int = 0,
) -> tuple[F64, F64, F64]: ...
def apparent_magnitude(intensity: F64, range_m: F64) -> F64: ...

# mesh
def load_mesh(
    path: str,
    material_names: list[str],
    scale: float = 1.0,
    default_material: str = "",
    aliases: dict[str, str] = ...,
) -> dict[str, Any]: ...

# visibility (self-shadowing: Embree ray casting over a cube-map direction grid)
def visibility_masks(
    corners: F64, normals: F64, grid_n: int, threads: int = 0
) -> NDArray[np.uint8]: ...
def grid_directions(grid_n: int) -> F64: ...

# nn (sequential 1-D networks from Keras layer dicts; see rsolc.ml.export)
class NNModel:
    def __init__(
        self, layers: list[dict[str, Any]], input_shape: tuple[int | None, int | None] | None = None
    ) -> None: ...
    def forward(self, x: F64, threads: int = 0) -> F64: ...
    def output_size(self, time: int, channels: int) -> int: ...
    @property
    def num_layers(self) -> int: ...
    @property
    def input_shape(self) -> tuple[int | None, int | None]: ...

def nn_forward(layers: list[dict[str, Any]], x: F64, threads: int = 0) -> F64: ...

# noise
def standard_normal(seed: int, curve_index: int, n: int) -> F64: ...
def digital_counts(
    mean: F64,
    variance: F64,
    seed: int,
    first_curve_index: int,
    full_well_e: float,
    adc_bits: int,
    threads: int = 0,
) -> tuple[F64, NDArray[np.int64]]: ...

# optimisation
def refine_beard_maxwell(
    x0: F64,
    lower: F64,
    upper: F64,
    sun: F64,
    observer: F64,
    measured: F64,
    weights: F64 | None = None,
    log_space: bool = False,
    xtol_rel: float = 1e-8,
    ftol_rel: float = 1e-12,
    max_evaluations: int = 20000,
    log_scale: list[bool] = ...,
    seed: int = 0,
) -> dict[str, Any]: ...
def refine_praxis(
    f: Callable[[F64], float],
    x0: F64,
    lower: F64,
    upper: F64,
    xtol_rel: float = 1e-8,
    ftol_rel: float = 1e-12,
    max_evaluations: int = 20000,
    seed: int = 0,
) -> dict[str, Any]: ...

# radiometry
class Telescope:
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
    def __init__(self) -> None: ...
    def validate(self) -> None: ...

class Atmosphere:
    r0_zenith_m: float
    sky_brightness_mag_arcsec2: float
    zenith_transmittance: float
    t_sun_k: float
    def __init__(self) -> None: ...
    def validate(self) -> None: ...

def band_solar_irradiance(
    lambda_lo_m: float, lambda_hi_m: float, t_sun_k: float = ...
) -> float: ...
def air_mass(zenith_rad: F64) -> F64: ...
def atmospheric_transmittance(zenith_rad: F64, tau_zenith: float) -> F64: ...
def fried_parameter(r0_zenith_m: float, zenith_rad: F64) -> F64: ...
def structure_constant(r0_zenith_m: float) -> float: ...
def ifov_rad(pixel_pitch_m: float, focal_length_m: float) -> float: ...
def sky_electron_rate(telescope: Telescope, atmosphere: Atmosphere) -> float: ...
def expected_signal(
    intensity: F64,
    range_m: F64,
    zenith_rad: F64,
    angular_rate_rad_s: F64,
    projected_area_m2: F64,
    illumination: F64,
    telescope: Telescope,
    atmosphere: Atmosphere,
    threads: int = 0,
) -> dict[str, F64]: ...
