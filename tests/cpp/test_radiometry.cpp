#include <gtest/gtest.h>

#include <cmath>

#include "rsolc/radiometry.hpp"
#include "rsolc/types.hpp"

using namespace rsolc;

TEST(Radiometry, BandIrradianceOfTheWholeSpectrumIsTheSolarConstant) {
  // Stefan–Boltzmann: sigma T^4 (R/AU)^2 = 1361 W/m^2 for T = 5772 K.
  const double total = band_solar_irradiance(1e-8, 1e-3, 5772.0);
  const double sigma_sb = 5.670374419e-8;
  const double expected =
      sigma_sb * std::pow(5772.0, 4) * std::pow(constants::r_sun_m / constants::au_m, 2);
  EXPECT_NEAR(total / expected, 1.0, 2e-3);
  const double band = band_solar_irradiance(4e-7, 7e-7, 5772.0);
  EXPECT_GT(band, 0.3 * expected);
  EXPECT_LT(band, 0.45 * expected);
}

TEST(Radiometry, AirMassAndTransmittance) {
  EXPECT_NEAR(air_mass(0.0), 1.0, 1e-3);
  EXPECT_NEAR(air_mass(60.0 * constants::pi / 180), 2.0, 0.01);
  EXPECT_NEAR(atmospheric_transmittance(0.0, 0.8), 0.8, 1e-3);
}

TEST(Atmosphere, FriedParameterScalesAsCosineToTheThreeFifths) {
  EXPECT_DOUBLE_EQ(fried_parameter(0.1, 0.0), 0.1);
  EXPECT_NEAR(fried_parameter(0.1, constants::pi / 3), 0.1 * std::pow(0.5, 0.6), 1e-15);
  // Eq. 21 with the implied Cn^2 gives back r0 at zenith.
  const double cn2 = structure_constant(0.05);
  const double k = 2 * constants::pi / 500e-9;
  EXPECT_NEAR(2.1 * std::pow(1.46 * k * k * cn2, -0.6), 0.05, 1e-15);
}

TEST(Radiometry, SignalChainHandValues) {
  Telescope tel;
  Atmosphere atm;
  const double intensity = 1e-3, range = 1e6, zenith = 0.3, rate = 0.0, area = 0.01, ill = 1.0;
  SignalInputs in{&intensity, &range, &zenith, &rate, &area, &ill, 1};
  double q_so, q_sky, m0, m, m_dl, frac, mean, var, snr;
  expected_signal(in, tel, atm, {&q_so, &q_sky, &m0, &m, &m_dl, &frac, &mean, &var, &snr}, 1);
  const double lam = 5.5e-7;
  const double m_orbit = band_solar_irradiance(4e-7, 7e-7, 5772.0);
  const double expect_q = m_orbit * 1e-15 * atmospheric_transmittance(zenith, 0.8) * 0.8 *
                          constants::pi * 0.25 / 4 * lam /
                          (constants::h_planck * constants::c_light) * 0.7;
  EXPECT_NEAR(q_so / expect_q, 1.0, 1e-13);
  EXPECT_DOUBLE_EQ(m, m0);  // at rest
  const double ifov = ifov_rad(tel.pixel_pitch_m, tel.focal_length_m);
  const double r0 = fried_parameter(0.05, zenith) * std::pow(lam / 5e-7, 1.2);
  const double width = std::sqrt(area) / (range * ifov) + lam / (r0 * ifov);
  EXPECT_NEAR(m0, width * width, 1e-12 * m0);
  EXPECT_NEAR(frac, std::min(1.0, 3.0 / width), 1e-15);
  EXPECT_NEAR(mean, frac * q_so * 0.1, 1e-12 * mean);
  const double bg = (0.5 + q_sky) * 0.1;
  EXPECT_NEAR(var, mean + m_dl * bg + m_dl * 2.25, 1e-12 * var);
  EXPECT_NEAR(snr, q_so * 0.1 / std::sqrt(q_so * 0.1 + 2 * m * bg + m * 2.25), 1e-12 * snr);
}

TEST(Radiometry, MotionSpreadsTheStreak) {
  Telescope tel;
  Atmosphere atm;
  const double intensity = 1e-3, range = 1e6, zenith = 0.3, area = 0.01, ill = 1.0;
  const double rates[2] = {0.0, 0.01};
  double m[2], frac[2], snr[2];
  for (int i = 0; i < 2; ++i) {
    SignalInputs in{&intensity, &range, &zenith, &rates[i], &area, &ill, 1};
    SignalOutputs out;
    out.m = &m[i];
    out.fraction = &frac[i];
    out.snr = &snr[i];
    expected_signal(in, tel, atm, out, 1);
  }
  EXPECT_GT(m[1], 10 * m[0]);
  EXPECT_DOUBLE_EQ(frac[1], frac[0]);  // the transect follows the streak
  EXPECT_LT(snr[1], snr[0]);
}

TEST(Radiometry, SkyBrightnessOfOneSunPerSquareArcsecond) {
  // A sky as bright as the Sun per arcsec^2 gives q = M (lam/hc) arcsec^-2 ...
  Telescope tel;
  Atmosphere atm;
  atm.sky_brightness_mag_arcsec2 = -26.74;
  const double arcsec = constants::pi / (180 * 3600);
  const double m_orbit = band_solar_irradiance(4e-7, 7e-7, 5772.0);
  const double photon = 5.5e-7 / (constants::h_planck * constants::c_light);
  const double fno = tel.focal_length_m / tel.aperture_m;
  const double expected = m_orbit * photon / (arcsec * arcsec) * constants::pi * 0.8 * 0.7 *
                          tel.pixel_pitch_m * tel.pixel_pitch_m / (1 + 4 * fno * fno);
  EXPECT_NEAR(sky_electron_rate(tel, atm) / expected, 1.0, 1e-13);
}

TEST(Radiometry, InvalidProfilesNameTheField) {
  Telescope tel;
  tel.aperture_m = -1;
  try {
    tel.validate();
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("aperture_m"), std::string::npos);
  }
}
