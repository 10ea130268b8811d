// Beard–Maxwell BRDF (paper Eq. 7, 28–33; docs/physics.md §1).
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "rsolc/types.hpp"

namespace rsolc {

// The eight parameters in their fixed order (n, k, sigma, psi, omega, B,
// rho_d, rho_v).
struct BeardMaxwell {
  double n = 1.5, k = 0.0, sigma = 0.1, psi = 0.1, omega = 0.1, B = 0.0, rho_d = 0.0, rho_v = 0.0;
  static constexpr std::size_t kParameters = 8;
  static BeardMaxwell from_array(const double* p);
  std::array<double, kParameters> to_array() const;
};

// Unpolarised Fresnel reflectance R_f(beta; n + ik) (Eq. 31).
double fresnel_reflectance(double cos_beta, double n, double k);

// The part of Eq. 7's geometry that depends only on the pair (sun,
// observer): the unit half vector h and the half phase angle beta. Shared by
// every material and facet of one sample.
struct PairGeometry {
  Vec3 half = Vec3::Zero();
  double beta = 0.0;
  double cos_beta = 0.0;
  bool valid = false;  // false when s = -o (no half vector)
};
PairGeometry pair_geometry(const Vec3& sun, const Vec3& obs);

// Terms that depend on the pair and the material, once per (sample,
// material): R_f(beta) and exp(-2 beta / psi).
struct MaterialTerms {
  double fresnel = 0.0;
  double shadow_exp = 0.0;
};
MaterialTerms material_terms(const BeardMaxwell& m, const PairGeometry& g);

// A_j-free facet contribution rho cos(theta_i) cos(theta_r) for a facet that
// faces both directions (ci > 0, cr > 0); the division-free form of
// docs/physics.md §2.
double weighted_reflectance(const BeardMaxwell& m, const PairGeometry& g, const MaterialTerms& t,
                            const Vec3& normal, double ci, double cr);

// rho in sr^-1; 0 unless the facet faces both the Sun and the observer.
double beard_maxwell(const BeardMaxwell& m, const Vec3& normal, const Vec3& sun, const Vec3& obs);

enum class ResidualSpace { linear, log };

// Lower floor for ln(rho) in the log-space residual (sr^-1).
constexpr double kLogFloor = 1e-12;

// Measurements taken with the surface normal along +z, with every
// geometry-only term of Eq. 7 computed once, so that evaluating a
// parameter set costs one Fresnel term and one exponential per row.
class MeasurementSet {
 public:
  // sun, obs: n x 3 unit vectors; weights may be null (all 1).
  MeasurementSet(const double* sun, const double* obs, const double* measured,
                 const double* weights, std::size_t n, ResidualSpace space);
  std::size_t size() const { return lit_.size(); }
  double model(const BeardMaxwell& m, std::size_t row) const;  // rho, sr^-1 (slow: tests)
  double residual(const BeardMaxwell& m) const;                // Eq. 8

 private:
  // rho (squared_residual false) or w (target - model)^2 per row into out.
  void evaluate(const BeardMaxwell& m, double* out, bool squared_residual) const;
  // Geometry-only terms per row, structure of arrays for the vector loop.
  std::vector<double> lit_, inv_cc_, inv_sum_, cos_beta_, sin2_beta_, two_beta_, theta_n_, cos_n_,
      cos2_n_, sin2_n_, target_, weight_;
  ResidualSpace space_;
};

// Eq. 8 residual for P parameter sets (params: P x 8) against N measurements
// taken with the surface normal along +z. weights may be null (all 1).
void brdf_residual(const double* params, std::size_t n_sets, const double* sun, const double* obs,
                   const double* measured, const double* weights, std::size_t n_meas,
                   ResidualSpace space, double* out, int threads);

// rho for one parameter set at N geometries (normals, sun, obs: N x 3; a
// normal row stride of 0 broadcasts one normal).
void beard_maxwell_batch(const BeardMaxwell& m, ConstMatrixView normals, const double* sun,
                         const double* obs, std::size_t n, double* out, int threads);

}  // namespace rsolc
