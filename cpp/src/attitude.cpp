#include "rsolc/attitude.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "rsolc/parallel.hpp"

namespace rsolc {

namespace {
constexpr const char* kNames[] = {"inactive",
                                  "tumbling",
                                  "stabilizing_damped",
                                  "stabilizing_constant",
                                  "accelerating_damped",
                                  "accelerating_constant"};
constexpr int kKinds = 6;
constexpr double kPi = 3.14159265358979323846;

bool damped(ManeuverKind k) {
  return k == ManeuverKind::stabilizing_damped || k == ManeuverKind::accelerating_damped;
}
bool constant_rate_change(ManeuverKind k) {
  return k == ManeuverKind::stabilizing_constant || k == ManeuverKind::accelerating_constant;
}
bool accelerating(ManeuverKind k) {
  return k == ManeuverKind::accelerating_damped || k == ManeuverKind::accelerating_constant;
}

// The stabilizing profile's rate and angle (accelerating ones are built on it).
double stab_rate(const Maneuver& m, double t) {
  if (damped(m.kind)) {
    const double a = std::log(2.0) / m.half_life_s;
    const double b = 2.0 * kPi / m.period_s;
    return m.omega0_rad_s * std::exp(-a * t) * std::cos(b * t);
  }
  if (m.alpha_rad_s2 == 0.0) return m.omega0_rad_s;
  return std::max(0.0, m.omega0_rad_s - m.alpha_rad_s2 * t);
}

double stab_angle(const Maneuver& m, double t) {
  if (damped(m.kind)) {
    const double a = std::log(2.0) / m.half_life_s;
    const double b = 2.0 * kPi / m.period_s;
    const double e = std::exp(-a * t);
    return m.omega0_rad_s * (e * (b * std::sin(b * t) - a * std::cos(b * t)) + a) / (a * a + b * b);
  }
  if (m.alpha_rad_s2 == 0.0) return m.omega0_rad_s * t;
  const double t_stop = m.omega0_rad_s / m.alpha_rad_s2;
  const double tt = std::min(t, t_stop);
  return m.omega0_rad_s * tt - 0.5 * m.alpha_rad_s2 * tt * tt;
}
}  // namespace

ManeuverKind maneuver_kind_from_name(const std::string& name) {
  for (int i = 0; i < kKinds; ++i)
    if (name == kNames[i]) return static_cast<ManeuverKind>(i);
  std::string known;
  for (int i = 0; i < kKinds; ++i) known += std::string(i ? ", " : "") + kNames[i];
  throw InvalidArgument("unknown maneuver kind '" + name + "'; expected one of " + known);
}

const char* maneuver_kind_name(ManeuverKind kind) { return kNames[static_cast<int>(kind)]; }

void Maneuver::validate() const {
  require(std::isfinite(omega0_rad_s) && omega0_rad_s >= 0.0,
          "omega0 must be finite and >= 0, got " + std::to_string(omega0_rad_s));
  if (damped(kind)) {
    require(half_life_s > 0.0 && std::isfinite(half_life_s),
            "half_life_s (gamma) must be > 0, got " + std::to_string(half_life_s));
    require(period_s > 0.0 && std::isfinite(period_s),
            "period_s (T) must be > 0, got " + std::to_string(period_s));
  }
  if (constant_rate_change(kind))
    require(alpha_rad_s2 >= 0.0 && std::isfinite(alpha_rad_s2),
            "alpha must be >= 0, got " + std::to_string(alpha_rad_s2));
  if (accelerating(kind))
    require(duration_s > 0.0 && std::isfinite(duration_s),
            "duration_s (T_s) must be > 0 for accelerating maneuvers, got " +
                std::to_string(duration_s));
}

double Maneuver::rate(double t) const {
  switch (kind) {
    case ManeuverKind::inactive:
      return 0.0;
    case ManeuverKind::tumbling:
      return omega0_rad_s;
    case ManeuverKind::stabilizing_damped:
    case ManeuverKind::stabilizing_constant:
      return stab_rate(*this, t);
    default:
      return stab_rate(*this, duration_s - t);
  }
}

double Maneuver::angle(double t) const {
  switch (kind) {
    case ManeuverKind::inactive:
      return 0.0;
    case ManeuverKind::tumbling:
      return omega0_rad_s * t;
    case ManeuverKind::stabilizing_damped:
    case ManeuverKind::stabilizing_constant:
      return stab_angle(*this, t);
    default:
      return stab_angle(*this, duration_s) - stab_angle(*this, duration_s - t);
  }
}

Mat3 rodrigues(const Vec3& axis, double angle) {
  const double norm = axis.norm();
  require(norm > 0.0 && std::isfinite(norm), "rotation axis must be a non-zero vector");
  const Vec3 k = axis / norm;
  Mat3 K;
  K << 0.0, -k.z(), k.y(), k.z(), 0.0, -k.x(), -k.y(), k.x(), 0.0;
  return Mat3::Identity() + std::sin(angle) * K + (1.0 - std::cos(angle)) * (K * K);
}

void rotate_to_mesh_frame(const Vec3& axis, const Mat3& initial, const double* angle,
                          const double* vectors, std::size_t n, double* out) {
  for (std::size_t i = 0; i < n; ++i) {
    const Mat3 r = rodrigues(axis, angle[i]) * initial;
    const Vec3 v(vectors[3 * i], vectors[3 * i + 1], vectors[3 * i + 2]);
    const Vec3 w = r.transpose() * v;
    out[3 * i] = w.x();
    out[3 * i + 1] = w.y();
    out[3 * i + 2] = w.z();
  }
}

void rotate_pairs_to_mesh_frame(const double* axes, const double* initials, const double* angles,
                                const double* a, const double* b, std::size_t n_sets, std::size_t n,
                                double* out_a, double* out_b, int threads) {
  parallel_for(
      n_sets, threads,
      [&](std::size_t begin, std::size_t end) {
        for (std::size_t s = begin; s < end; ++s) {
          const Vec3 axis(axes[3 * s], axes[3 * s + 1], axes[3 * s + 2]);
          Mat3 init;
          for (int row = 0; row < 3; ++row)
            for (int col = 0; col < 3; ++col) init(row, col) = initials[9 * s + 3 * row + col];
          const double* ang = angles + s * n;
          const std::size_t off = 3 * n * s;
          for (std::size_t i = 0; i < n; ++i) {
            const Mat3 r = rodrigues(axis, ang[i]) * init;
            const Vec3 va(a[off + 3 * i], a[off + 3 * i + 1], a[off + 3 * i + 2]);
            const Vec3 vb(b[off + 3 * i], b[off + 3 * i + 1], b[off + 3 * i + 2]);
            const Vec3 wa = r.transpose() * va;
            const Vec3 wb = r.transpose() * vb;
            for (int c = 0; c < 3; ++c) {
              out_a[off + 3 * i + c] = wa[c];
              out_b[off + 3 * i + c] = wb[c];
            }
          }
        }
      },
      1);
}

}  // namespace rsolc
