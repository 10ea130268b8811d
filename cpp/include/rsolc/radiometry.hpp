// Radiometry, atmosphere, sampling and noise (paper Appendix A, Eq. 11–27;
// docs/physics.md §4–§6).
#pragma once

#include <cstddef>
#include <cstdint>

namespace rsolc {

namespace constants {
constexpr double h_planck = 6.62607015e-34;   // J s
constexpr double c_light = 299792458.0;       // m/s
constexpr double k_boltzmann = 1.380649e-23;  // J/K
constexpr double r_sun_m = 6.957e8;           // IAU nominal solar radius
constexpr double au_m = 1.495978707e11;
constexpr double t_sun_k = 5772.0;  // IAU 2015 nominal effective temperature
constexpr double sun_magnitude = -26.74;
constexpr double pi = 3.14159265358979323846;
}  // namespace constants

struct Telescope {
  double aperture_m = 0.5;
  double focal_length_m = 2.0;
  double pixel_pitch_m = 6.5e-6;
  double quantum_efficiency = 0.7;
  double optical_transmittance = 0.8;
  double lambda_lo_m = 4.0e-7;
  double lambda_hi_m = 7.0e-7;
  double integration_time_s = 0.1;
  double dark_current_e_s = 0.5;  // per pixel
  double read_noise_e = 1.5;      // rms per pixel
  double binning = 1.0;
  double full_well_e = 30000.0;
  int adc_bits = 16;
  double transect_width_px = 3.0;

  double mean_wavelength_m() const { return 0.5 * (lambda_lo_m + lambda_hi_m); }
  void validate() const;  // throws InvalidArgument naming the field
};

// Conditions at the site.
struct Atmosphere {
  double r0_zenith_m = 0.05;                 // Fried parameter at 500 nm
  double sky_brightness_mag_arcsec2 = 18.0;  // V-band surface brightness
  double zenith_transmittance = 0.8;
  double t_sun_k = constants::t_sun_k;
  void validate() const;
};

// Eq. 11, W/m^2 in [lo, hi] (64-point Gauss–Legendre).
double band_solar_irradiance(double lambda_lo_m, double lambda_hi_m, double t_sun_k);

double air_mass(double zenith_rad);  // Kasten & Young (1989)
double atmospheric_transmittance(double zenith_rad, double tau_zenith);

// Eq. 21 inverted: r0 at 500 nm at a zenith angle, and the implied C_n^2.
double fried_parameter(double r0_zenith_m, double zenith_rad);
double structure_constant(double r0_zenith_m);
double ifov_rad(double pixel_pitch_m, double focal_length_m);

// Eq. 17–19, e-/pixel/s.
double sky_electron_rate(const Telescope& tel, const Atmosphere& atm);

// Per-sample inputs of the radiometric chain, each an array of n values.
struct SignalInputs {
  const double* intensity = nullptr;  // m^2 sr^-1 (kernel output)
  const double* range_m = nullptr;
  const double* zenith_rad = nullptr;
  const double* angular_rate_rad_s = nullptr;  // apparent rate on the sky
  const double* projected_area_m2 = nullptr;
  const double* illumination = nullptr;  // solar-disc fraction seen, [0, 1]
  std::size_t n = 0;
};

struct SignalOutputs {
  double* q_so = nullptr;      // e-/s
  double* q_sky = nullptr;     // e-/px/s
  double* m0 = nullptr;        // px at rest (Eq. 23)
  double* m = nullptr;         // px occupied (Eq. 22)
  double* m_dl = nullptr;      // px in the extraction transect (Eq. 24)
  double* fraction = nullptr;  // captured fraction in [0, 1]
  double* mean = nullptr;      // e- (Eq. 26)
  double* variance = nullptr;  // e-^2 (Eq. 26)
  double* snr = nullptr;       // Eq. 25
};

// Eq. 12–26 for n samples. Output pointers may be null.
void expected_signal(const SignalInputs& in, const Telescope& tel, const Atmosphere& atm,
                     const SignalOutputs& out, int threads);

}  // namespace rsolc
