#include <gtest/gtest.h>

#include <cmath>

#include "rsolc/brdf.hpp"

using rsolc::BeardMaxwell;
using rsolc::Vec3;

namespace {

// Table 2 of the paper.
const BeardMaxwell kWhitePaint{1.99, 1.63, 0.15, 0.02, 0.06, 0.06, 0.02, 0.08};
const BeardMaxwell kAluminum{3.75, 4.47, 0.15, 0.13, 0.04, 0.01, 0.004, 0.003};
const BeardMaxwell kSolarPanel{2.88, 0.21, 0.16, 0.07, 0.04, 0.003, 0.05, 0.004};

constexpr double kDeg = 3.14159265358979323846 / 180.0;

Vec3 direction(double theta_deg, double phi_deg) {
  const double t = theta_deg * kDeg, p = phi_deg * kDeg;
  return {std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)};
}

const Vec3 kUp(0, 0, 1);

}  // namespace

TEST(Fresnel, NormalIncidenceMatchesClosedForm) {
  for (double n : {1.2, 1.99, 2.88, 3.75}) {
    for (double k : {0.0, 0.21, 1.63, 4.47}) {
      const double expected = ((n - 1) * (n - 1) + k * k) / ((n + 1) * (n + 1) + k * k);
      EXPECT_NEAR(rsolc::fresnel_reflectance(1.0, n, k), expected, 1e-14) << n << " " << k;
    }
  }
}

TEST(Fresnel, GrazingIncidenceReflectsEverything) {
  EXPECT_NEAR(rsolc::fresnel_reflectance(0.0, 1.5, 0.0), 1.0, 1e-12);
  EXPECT_NEAR(rsolc::fresnel_reflectance(0.0, 3.75, 4.47), 1.0, 1e-12);
}

TEST(BeardMaxwell, TableTwoCheckValues) {
  // ERRATA check values: white paint specular at 10 deg, aluminium backscatter.
  EXPECT_NEAR(rsolc::beard_maxwell(kWhitePaint, kUp, direction(10, 0), direction(10, 180)), 0.276,
              0.002);
  EXPECT_NEAR(rsolc::beard_maxwell(kAluminum, kUp, direction(10, 0), direction(10, 0)), 0.037,
              0.002);
  EXPECT_NEAR(rsolc::beard_maxwell(kAluminum, kUp, direction(10, 0), direction(10, 180)), 0.080,
              0.002);
}

TEST(BeardMaxwell, ReciprocityToTwelveDigits) {
  const BeardMaxwell mats[] = {kWhitePaint, kAluminum, kSolarPanel};
  for (const auto& m : mats)
    for (double ti : {0.0, 5.0, 30.0, 61.0, 85.0})
      for (double tr : {3.0, 20.0, 45.0, 79.0})
        for (double dphi : {0.0, 40.0, 120.0, 180.0, 290.0}) {
          const Vec3 s = direction(ti, 17.0), o = direction(tr, 17.0 + dphi);
          const double a = rsolc::beard_maxwell(m, kUp, s, o);
          const double b = rsolc::beard_maxwell(m, kUp, o, s);
          EXPECT_NEAR(a, b, 1e-12 * std::max(1.0, std::abs(a)));
        }
}

TEST(BeardMaxwell, ZeroWhenNotLitOrNotSeen) {
  EXPECT_EQ(rsolc::beard_maxwell(kWhitePaint, kUp, direction(100, 0), direction(10, 0)), 0.0);
  EXPECT_EQ(rsolc::beard_maxwell(kWhitePaint, kUp, direction(10, 0), direction(95, 0)), 0.0);
}

// Directional-hemispherical reflectance: integral of rho cos(theta_r) over the
// outgoing hemisphere, by midpoint quadrature in (cos theta_r, phi).
TEST(BeardMaxwell, DirectionalHemisphericalReflectanceAtMostOne) {
  const BeardMaxwell mats[] = {kWhitePaint, kAluminum, kSolarPanel};
  const int n_mu = 400, n_phi = 400;
  for (const auto& m : mats) {
    for (double ti = 0.0; ti <= 80.0; ti += 10.0) {
      const Vec3 s = direction(ti, 0.0);
      double total = 0.0;
      for (int a = 0; a < n_mu; ++a) {
        const double mu = (a + 0.5) / n_mu;  // cos theta_r
        const double sin_r = std::sqrt(1 - mu * mu);
        for (int b = 0; b < n_phi; ++b) {
          const double phi = (b + 0.5) * 2.0 * 3.14159265358979323846 / n_phi;
          const Vec3 o(sin_r * std::cos(phi), sin_r * std::sin(phi), mu);
          total += rsolc::beard_maxwell(m, kUp, s, o) * mu;
        }
      }
      total *= (1.0 / n_mu) * (2.0 * 3.14159265358979323846 / n_phi);
      EXPECT_LE(total, 1.0) << "theta_i = " << ti;
      EXPECT_GT(total, 0.0);
    }
  }
}

TEST(BrdfResidual, ZeroAtTruthAndBatchMatchesSingle) {
  const int n = 50;
  std::vector<double> sun(3 * n), obs(3 * n), meas(n);
  for (int v = 0; v < n; ++v) {
    const Vec3 s = direction(5 + v, 10.0 * v), o = direction(60 - v, 200.0 - 3.0 * v);
    for (int c = 0; c < 3; ++c) {
      sun[3 * v + c] = s[c];
      obs[3 * v + c] = o[c];
    }
    meas[v] = rsolc::beard_maxwell(kAluminum, kUp, s, o);
  }
  const auto truth = kAluminum.to_array();
  const auto other = kWhitePaint.to_array();
  std::vector<double> params(truth.begin(), truth.end());
  params.insert(params.end(), other.begin(), other.end());
  double out[2];
  rsolc::brdf_residual(params.data(), 2, sun.data(), obs.data(), meas.data(), nullptr, n,
                       rsolc::ResidualSpace::linear, out, 2);
  EXPECT_NEAR(out[0], 0.0, 1e-24);
  EXPECT_GT(out[1], 1e-6);
  double single = 0.0;
  rsolc::brdf_residual(other.data(), 1, sun.data(), obs.data(), meas.data(), nullptr, n,
                       rsolc::ResidualSpace::linear, &single, 1);
  EXPECT_EQ(single, out[1]);
  rsolc::brdf_residual(params.data(), 2, sun.data(), obs.data(), meas.data(), nullptr, n,
                       rsolc::ResidualSpace::log, out, 1);
  EXPECT_NEAR(out[0], 0.0, 1e-20);
  EXPECT_GT(out[1], 1e-3);
}
