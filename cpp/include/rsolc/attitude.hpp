// Attitude maneuvers (paper Sect. 4.1, Eq. 4–6; docs/physics.md §3).
#pragma once

#include <cstddef>
#include <string>

#include "rsolc/types.hpp"

namespace rsolc {

enum class ManeuverKind {
  inactive,
  tumbling,
  stabilizing_damped,
  stabilizing_constant,
  accelerating_damped,
  accelerating_constant,
};

ManeuverKind maneuver_kind_from_name(const std::string& name);
const char* maneuver_kind_name(ManeuverKind kind);

struct Maneuver {
  ManeuverKind kind = ManeuverKind::inactive;
  double omega0_rad_s = 0.0;  // initial rate (>= 0)
  double half_life_s = 0.0;   // gamma, damped forms
  double period_s = 0.0;      // T, damped forms
  double alpha_rad_s2 = 0.0;  // deceleration, constant forms (> 0)
  double duration_s = 0.0;    // T_s, the curve length (accelerating forms)

  // Throws InvalidArgument naming the offending parameter.
  void validate() const;
  double rate(double t) const;   // omega(t), rad/s
  double angle(double t) const;  // theta(t) = int_0^t omega, rad
};

// Euler–Rodrigues rotation about a unit axis (Eq. 6).
Mat3 rodrigues(const Vec3& axis, double angle);

// v_mesh = (R_att(angle_i) R0)^T v_i for T vectors (row-major T x 3).
void rotate_to_mesh_frame(const Vec3& axis, const Mat3& initial, const double* angle,
                          const double* vectors, std::size_t n, double* out);

// The same for n_sets attitudes of n samples each, two vector series at once
// (the Sun and the observer share each sample's matrix, computed once):
// axes n_sets x 3, initials n_sets x 9 (row-major), angles n_sets x n, a and b
// n_sets x n x 3 (row-major); bit for bit the per-set results.
void rotate_pairs_to_mesh_frame(const double* axes, const double* initials, const double* angles,
                                const double* a, const double* b, std::size_t n_sets, std::size_t n,
                                double* out_a, double* out_b, int threads);

}  // namespace rsolc
