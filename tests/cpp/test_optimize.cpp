#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "rsolc/brdf.hpp"
#include "rsolc/optimize.hpp"

TEST(Praxis, FindsTheMinimumOfABoundedQuadratic) {
  auto f = [](const double* x) {
    return (x[0] - 0.3) * (x[0] - 0.3) + 10 * (x[1] + 1.2) * (x[1] + 1.2);
  };
  const auto r = rsolc::refine_praxis(f, {0.9, 0.0}, {0.0, -2.0}, {1.0, 2.0}, {});
  EXPECT_NEAR(r.x[0], 0.3, 1e-5);
  EXPECT_NEAR(r.x[1], -1.2, 1e-5);
  EXPECT_GT(r.evaluations, 0);
}

TEST(Praxis, StaysInsideTheBoxWhenTheMinimumIsOutside) {
  auto f = [](const double* x) { return (x[0] - 5.0) * (x[0] - 5.0); };
  const auto r = rsolc::refine_praxis(f, {0.5}, {0.0}, {1.0}, {});
  EXPECT_LE(r.x[0], 1.0);
  // The sine map flattens f at the wall, so PRAXIS stops a little short of it.
  EXPECT_NEAR(r.x[0], 1.0, 1e-3);
}

TEST(Praxis, RejectsAStartOutsideTheBounds) {
  auto f = [](const double* x) { return x[0]; };
  EXPECT_THROW(rsolc::refine_praxis(f, {2.0}, {0.0}, {1.0}, {}), rsolc::InvalidArgument);
}

TEST(Praxis, RefinesABeardMaxwellFitTowardTheTruth) {
  const rsolc::BeardMaxwell truth{2.88, 0.21, 0.16, 0.07, 0.04, 0.003, 0.05, 0.004};
  const double d = 3.14159265358979323846 / 180;
  std::vector<double> sun, obs, meas;
  for (double ti : {10.0, 30.0, 50.0})
    for (double tr = 0.0; tr <= 70.0; tr += 5.0)
      for (double phi : {0.0, 90.0, 180.0}) {
        const rsolc::Vec3 s(std::sin(ti * d), 0, std::cos(ti * d));
        const rsolc::Vec3 o(std::sin(tr * d) * std::cos(phi * d),
                            std::sin(tr * d) * std::sin(phi * d), std::cos(tr * d));
        sun.insert(sun.end(), {s.x(), s.y(), s.z()});
        obs.insert(obs.end(), {o.x(), o.y(), o.z()});
        meas.push_back(rsolc::beard_maxwell(truth, {0, 0, 1}, s, o));
      }
  const std::vector<double> lo{1, 0, 0.01, 0.001, 0.001, 0, 0, 0};
  const std::vector<double> hi{5, 6, 1, 1, 1, 1, 1, 1};
  const std::vector<double> start{2.5, 0.5, 0.2, 0.1, 0.06, 0.01, 0.03, 0.01};
  double before = 0.0;
  rsolc::brdf_residual(start.data(), 1, sun.data(), obs.data(), meas.data(), nullptr, meas.size(),
                       rsolc::ResidualSpace::linear, &before, 1);
  const auto r =
      rsolc::refine_beard_maxwell(start, lo, hi, sun.data(), obs.data(), meas.data(), nullptr,
                                  meas.size(), rsolc::ResidualSpace::linear, {});
  EXPECT_LT(r.value, 1e-3 * before);
  for (std::size_t i = 0; i < 8; ++i) {
    EXPECT_GE(r.x[i], lo[i]);
    EXPECT_LE(r.x[i], hi[i]);
  }
}
