#include <gtest/gtest.h>

#include <cmath>

#include <Eigen/LU>

#include "rsolc/attitude.hpp"

using rsolc::Maneuver;
using rsolc::ManeuverKind;

namespace {
constexpr double kPi = 3.14159265358979323846;

Maneuver make(ManeuverKind kind, double w0, double gamma = 0, double period = 0, double alpha = 0,
              double duration = 120) {
  Maneuver m;
  m.kind = kind;
  m.omega0_rad_s = w0;
  m.half_life_s = gamma;
  m.period_s = period;
  m.alpha_rad_s2 = alpha;
  m.duration_s = duration;
  m.validate();
  return m;
}

// Simpson's rule on omega(t), for angles to compare with the closed forms.
double integrate_rate(const Maneuver& m, double t, int n = 20000) {
  const double h = t / n;
  double s = m.rate(0) + m.rate(t);
  for (int i = 1; i < n; ++i) s += (i % 2 ? 4.0 : 2.0) * m.rate(i * h);
  return s * h / 3.0;
}
}  // namespace

TEST(Maneuver, InactiveAndTumbling) {
  const auto still = make(ManeuverKind::inactive, 0.3);
  EXPECT_EQ(still.rate(10), 0.0);
  EXPECT_EQ(still.angle(10), 0.0);
  const auto tumble = make(ManeuverKind::tumbling, 12 * kPi / 180);
  EXPECT_DOUBLE_EQ(tumble.rate(50), 12 * kPi / 180);
  // 12 deg/s is a full turn every 30 s (paper Fig. 8a).
  EXPECT_NEAR(tumble.angle(30), 2 * kPi, 1e-12);
}

TEST(Maneuver, DampedHandValues) {
  // omega0 = 1 rad/s, gamma = 10 s, T = 20 s.
  const auto m = make(ManeuverKind::stabilizing_damped, 1.0, 10.0, 20.0);
  EXPECT_DOUBLE_EQ(m.rate(0), 1.0);
  EXPECT_NEAR(m.rate(10), 0.5 * std::cos(kPi), 1e-15);  // half-life, half period
  EXPECT_NEAR(m.rate(5), std::pow(0.5, 0.5) * std::cos(kPi / 2), 1e-15);
  EXPECT_NEAR(m.rate(20), 0.25, 1e-15);
  // theta(20) by hand: a = ln2/10, b = pi/10, theta = (e^{-2 ln 2}(0 - a) + a)/(a^2+b^2)
  const double a = std::log(2.0) / 10, b = kPi / 10;
  EXPECT_NEAR(m.angle(20), (a - 0.25 * a) / (a * a + b * b), 1e-14);
  for (double t : {0.0, 3.3, 17.0, 61.0, 120.0})
    EXPECT_NEAR(m.angle(t), integrate_rate(m, t), 1e-9) << t;
}

TEST(Maneuver, ConstantStabilizingStopsAndHolds) {
  // Fig. 3: omega0 = 10 deg/s, alpha = 0.067 deg/s^2 stops after ~149 s.
  const double d = kPi / 180;
  const auto m = make(ManeuverKind::stabilizing_constant, 1.0, 0, 0, 0.1);
  EXPECT_DOUBLE_EQ(m.rate(4), 0.6);
  EXPECT_EQ(m.rate(10), 0.0);
  EXPECT_EQ(m.rate(50), 0.0);
  EXPECT_NEAR(m.angle(4), 4 - 0.05 * 16, 1e-14);
  EXPECT_NEAR(m.angle(10), 5.0, 1e-14);
  EXPECT_NEAR(m.angle(100), 5.0, 1e-14);
  const auto fig3 = make(ManeuverKind::stabilizing_constant, 10 * d, 0, 0, 0.067 * d);
  EXPECT_NEAR(fig3.rate(120), (10 - 0.067 * 120) * d, 1e-15);
}

TEST(Maneuver, AcceleratingIsStabilizingReversed) {
  const double ts = 120;
  const auto s1 = make(ManeuverKind::stabilizing_damped, 0.4, 45, 48, 0, ts);
  const auto a1 = make(ManeuverKind::accelerating_damped, 0.4, 45, 48, 0, ts);
  const auto s2 = make(ManeuverKind::stabilizing_constant, 0.2, 0, 0, 0.003, ts);
  const auto a2 = make(ManeuverKind::accelerating_constant, 0.2, 0, 0, 0.003, ts);
  for (double t : {0.0, 1.0, 33.0, 90.0, 120.0}) {
    EXPECT_NEAR(a1.rate(t), s1.rate(ts - t), 1e-15);
    EXPECT_NEAR(a2.rate(t), s2.rate(ts - t), 1e-15);
    EXPECT_NEAR(a1.angle(t), integrate_rate(a1, t), 1e-9);
  }
  // The constant profile has a kink where it stops (Simpson is no check
  // there); by hand, Theta_s(t) = 0.2 t - 0.0015 t^2 until t = 66.67 s, then
  // 0.04/0.006, and theta_a(t) = Theta_s(120) - Theta_s(120 - t).
  EXPECT_NEAR(a2.angle(30), 0.0, 1e-15);
  EXPECT_NEAR(a2.angle(90), 0.04 / 0.006 - (0.2 * 30 - 0.0015 * 900), 1e-14);
  EXPECT_NEAR(a2.angle(120), 0.04 / 0.006, 1e-14);
  EXPECT_EQ(a2.rate(0), 0.0);  // 0.2 - 0.003*120 < 0: at rest at the start
  EXPECT_DOUBLE_EQ(a2.rate(120), 0.2);
}

TEST(Maneuver, InvalidParametersAreRejected) {
  Maneuver m;
  m.kind = ManeuverKind::stabilizing_damped;
  m.omega0_rad_s = 0.1;
  m.half_life_s = 0.0;
  m.period_s = 10;
  EXPECT_THROW(m.validate(), rsolc::InvalidArgument);
  EXPECT_THROW(rsolc::maneuver_kind_from_name("wobbling"), rsolc::InvalidArgument);
  EXPECT_EQ(rsolc::maneuver_kind_from_name("tumbling"), ManeuverKind::tumbling);
}

TEST(Rodrigues, OrthonormalWithUnitDeterminant) {
  const rsolc::Vec3 axes[] = {{1, 0, 0}, {0, 0, 2}, {1, 2, 3}, {-0.3, 0.9, -0.1}};
  for (const auto& k : axes)
    for (double th : {0.0, 0.1, 1.0, 2.5, kPi, 5.9, -1.3}) {
      const rsolc::Mat3 r = rsolc::rodrigues(k, th);
      EXPECT_NEAR((r * r.transpose() - rsolc::Mat3::Identity()).norm(), 0.0, 1e-14);
      EXPECT_NEAR(r.determinant(), 1.0, 1e-14);
      EXPECT_NEAR((r * k.normalized() - k.normalized()).norm(), 0.0, 1e-14);  // axis fixed
    }
  // Quarter turn about z takes x to y.
  const rsolc::Mat3 q = rsolc::rodrigues({0, 0, 1}, kPi / 2);
  EXPECT_NEAR((q * rsolc::Vec3(1, 0, 0) - rsolc::Vec3(0, 1, 0)).norm(), 0.0, 1e-15);
}

TEST(Rodrigues, MeshFrameRotationPreservesDotProducts) {
  const rsolc::Vec3 axis(0.2, -0.5, 0.8);
  const rsolc::Mat3 r0 = rsolc::rodrigues({1, 1, 0}, 0.7);
  const double angle[2] = {0.0, 1.1};
  const double v[6] = {1, 0, 0, 0, 0.6, 0.8};
  double out[6];
  rsolc::rotate_to_mesh_frame(axis, r0, angle, v, 2, out);
  const rsolc::Vec3 n0(0.3, 0.4, std::sqrt(0.75));
  for (int i = 0; i < 2; ++i) {
    const rsolc::Vec3 body = rsolc::rodrigues(axis, angle[i]) * r0 * n0;
    const rsolc::Vec3 vi(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
    const rsolc::Vec3 wi(out[3 * i], out[3 * i + 1], out[3 * i + 2]);
    EXPECT_NEAR(body.dot(vi), n0.dot(wi), 1e-15);
  }
}
