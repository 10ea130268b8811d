#include "rsolc/radiometry.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "rsolc/parallel.hpp"
#include "rsolc/types.hpp"

namespace rsolc {

using namespace constants;

namespace {

constexpr int kQuadrature = 16;         // nodes per panel
constexpr double kPanelWidth = 100e-9;  // m; panels of at most this width

// Gauss–Legendre nodes and weights on [-1, 1] by Newton iteration on P_n.
struct GaussLegendre {
  std::array<double, kQuadrature> x{}, w{};
  GaussLegendre() {
    const int n = kQuadrature;
    for (int i = 0; i < (n + 1) / 2; ++i) {
      double z = std::cos(pi * (i + 0.75) / (n + 0.5));
      double dp = 0.0;
      for (int iter = 0; iter < 100; ++iter) {
        double p0 = 1.0, p1 = 0.0;
        for (int j = 1; j <= n; ++j) {
          const double p2 = p1;
          p1 = p0;
          p0 = ((2.0 * j - 1.0) * z * p1 - (j - 1.0) * p2) / j;
        }
        dp = n * (z * p0 - p1) / (z * z - 1.0);
        const double dz = p0 / dp;
        z -= dz;
        if (std::abs(dz) < 1e-16) break;
      }
      x[i] = -z;
      x[n - 1 - i] = z;
      w[i] = w[n - 1 - i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
  }
};

void check_positive(double v, const char* name) {
  require(std::isfinite(v) && v > 0.0,
          std::string(name) + " must be a finite number > 0, got " + std::to_string(v));
}
void check_unit(double v, const char* name) {
  require(std::isfinite(v) && v > 0.0 && v <= 1.0,
          std::string(name) + " must be in (0, 1], got " + std::to_string(v));
}
void check_non_negative(double v, const char* name) {
  require(std::isfinite(v) && v >= 0.0,
          std::string(name) + " must be a finite number >= 0, got " + std::to_string(v));
}

}  // namespace

void Telescope::validate() const {
  check_positive(aperture_m, "aperture_m");
  check_positive(focal_length_m, "focal_length_m");
  check_positive(pixel_pitch_m, "pixel_pitch_m");
  check_unit(quantum_efficiency, "quantum_efficiency");
  check_unit(optical_transmittance, "optical_transmittance");
  check_positive(lambda_lo_m, "lambda_lo_m");
  check_positive(lambda_hi_m, "lambda_hi_m");
  require(lambda_hi_m > lambda_lo_m, "lambda_hi_m must exceed lambda_lo_m");
  check_positive(integration_time_s, "integration_time_s");
  check_non_negative(dark_current_e_s, "dark_current_e_s");
  check_non_negative(read_noise_e, "read_noise_e");
  check_positive(binning, "binning");
  check_positive(full_well_e, "full_well_e");
  require(adc_bits >= 1 && adc_bits <= 32,
          "adc_bits must be in 1..32, got " + std::to_string(adc_bits));
  check_positive(transect_width_px, "transect_width_px");
}

void Atmosphere::validate() const {
  check_positive(r0_zenith_m, "r0_zenith_m");
  require(std::isfinite(sky_brightness_mag_arcsec2), "sky_brightness_mag_arcsec2 must be finite");
  check_unit(zenith_transmittance, "zenith_transmittance");
  check_positive(t_sun_k, "t_sun_k");
}

double band_solar_irradiance(double lambda_lo_m, double lambda_hi_m, double t_sun_k) {
  static const GaussLegendre gl;
  require(lambda_hi_m > lambda_lo_m && lambda_lo_m > 0.0, "need 0 < lambda_lo_m < lambda_hi_m");
  const double dilution = (r_sun_m / au_m) * (r_sun_m / au_m);
  const auto panels =
      static_cast<long>(std::max(1.0, std::ceil((lambda_hi_m - lambda_lo_m) / kPanelWidth)));
  const double width = (lambda_hi_m - lambda_lo_m) / static_cast<double>(panels);
  double total = 0.0;
  for (long p = 0; p < panels; ++p) {
    const double mid = lambda_lo_m + (static_cast<double>(p) + 0.5) * width;
    double sum = 0.0;
    for (int i = 0; i < kQuadrature; ++i) {
      const double lam = mid + 0.5 * width * gl.x[i];
      const double planck =
          2.0 * pi * h_planck * c_light * c_light /
          (std::pow(lam, 5) * std::expm1(h_planck * c_light / (lam * k_boltzmann * t_sun_k)));
      sum += gl.w[i] * planck;
    }
    total += 0.5 * width * sum;
  }
  return dilution * total;
}

double air_mass(double zenith_rad) {
  const double z_deg = zenith_rad * 180.0 / pi;
  return 1.0 / (std::cos(zenith_rad) + 0.50572 * std::pow(96.07995 - z_deg, -1.6364));
}

double atmospheric_transmittance(double zenith_rad, double tau_zenith) {
  return std::pow(tau_zenith, air_mass(zenith_rad));
}

double fried_parameter(double r0_zenith_m, double zenith_rad) {
  return r0_zenith_m * std::pow(std::cos(zenith_rad), 0.6);
}

double structure_constant(double r0_zenith_m) {
  const double kwave = 2.0 * pi / 500e-9;
  // r0 = 2.1 [1.46 k^2 Cn2]^(-3/5)  =>  Cn2 = (r0/2.1)^(-5/3) / (1.46 k^2)
  return std::pow(r0_zenith_m / 2.1, -5.0 / 3.0) / (1.46 * kwave * kwave);
}

double ifov_rad(double pixel_pitch_m, double focal_length_m) {
  return 2.0 * std::atan(pixel_pitch_m / (2.0 * focal_length_m));
}

double sky_electron_rate(const Telescope& tel, const Atmosphere& atm) {
  const double m_orbit = band_solar_irradiance(tel.lambda_lo_m, tel.lambda_hi_m, atm.t_sun_k);
  const double photon = tel.mean_wavelength_m() / (h_planck * c_light);
  const double arcsec_per_rad = 180.0 * 3600.0 / pi;
  const double l_sky = m_orbit * photon * arcsec_per_rad * arcsec_per_rad *
                       std::pow(10.0, -0.4 * (atm.sky_brightness_mag_arcsec2 - sun_magnitude));
  const double f_number = tel.focal_length_m / tel.aperture_m;
  return l_sky * pi * tel.optical_transmittance * tel.quantum_efficiency * tel.pixel_pitch_m *
         tel.pixel_pitch_m / (1.0 + 4.0 * f_number * f_number);
}

void expected_signal(const SignalInputs& in, const Telescope& tel, const Atmosphere& atm,
                     const SignalOutputs& out, int threads) {
  tel.validate();
  atm.validate();
  const double m_orbit = band_solar_irradiance(tel.lambda_lo_m, tel.lambda_hi_m, atm.t_sun_k);
  const double lam = tel.mean_wavelength_m();
  const double photon = lam / (h_planck * c_light);
  const double collect = tel.optical_transmittance * pi * tel.aperture_m * tel.aperture_m / 4.0 *
                         photon * tel.quantum_efficiency;
  const double q_sky = sky_electron_rate(tel, atm);
  const double ifov = ifov_rad(tel.pixel_pitch_m, tel.focal_length_m);
  const double r0_scale = std::pow(lam / 500e-9, 1.2);
  const double t = tel.integration_time_s;
  const double read_var = tel.read_noise_e * tel.read_noise_e / (tel.binning * tel.binning);
  const double background = (tel.dark_current_e_s + q_sky) * t;
  parallel_for(
      in.n, threads,
      [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) {
          const double range = in.range_m[i];
          const double zenith = in.zenith_rad[i];
          const double q_so = m_orbit * in.illumination[i] * in.intensity[i] / (range * range) *
                              atmospheric_transmittance(zenith, atm.zenith_transmittance) * collect;
          const double r0 = fried_parameter(atm.r0_zenith_m, zenith) * r0_scale;
          const double width =
              std::sqrt(in.projected_area_m2[i]) / (range * ifov) + lam / (r0 * ifov);
          const double m0 = width * width;
          const double m = m0 + width * in.angular_rate_rad_s[i] * t / ifov;
          const double m_dl = tel.transect_width_px * m / width;
          const double fraction = std::clamp(m_dl / m, 0.0, 1.0);
          const double mean = fraction * q_so * t;
          const double variance = mean + m_dl * background + m_dl * read_var;
          const double snr = q_so * t / std::sqrt(q_so * t + 2.0 * m * background + m * read_var);
          if (out.q_so) out.q_so[i] = q_so;
          if (out.q_sky) out.q_sky[i] = q_sky;
          if (out.m0) out.m0[i] = m0;
          if (out.m) out.m[i] = m;
          if (out.m_dl) out.m_dl[i] = m_dl;
          if (out.fraction) out.fraction[i] = fraction;
          if (out.mean) out.mean[i] = mean;
          if (out.variance) out.variance[i] = variance;
          if (out.snr) out.snr[i] = snr;
        }
      },
      1024);
}

}  // namespace rsolc
