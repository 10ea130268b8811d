#include "rsolc/brdf.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "rsolc/parallel.hpp"

namespace rsolc {

BeardMaxwell BeardMaxwell::from_array(const double* p) {
  BeardMaxwell m;
  m.n = p[0];
  m.k = p[1];
  m.sigma = p[2];
  m.psi = p[3];
  m.omega = p[4];
  m.B = p[5];
  m.rho_d = p[6];
  m.rho_v = p[7];
  return m;
}

std::array<double, BeardMaxwell::kParameters> BeardMaxwell::to_array() const {
  return {n, k, sigma, psi, omega, B, rho_d, rho_v};
}

double fresnel_reflectance(double cos_beta, double n, double k) {
  // Real arithmetic for the complex Fresnel coefficients of n* = n + ik:
  // w = sqrt(n*^2 - sin^2 beta) = u + iv on the principal branch (u >= 0;
  // v >= 0 since Im n*^2 = 2nk >= 0), each root taken where it is stable.
  const double c = cos_beta;
  const double nr = n * n - k * k;  // Re n*^2
  const double ni = 2.0 * n * k;    // Im n*^2
  const double a = nr - std::max(0.0, 1.0 - c * c);
  const double r = std::sqrt(a * a + ni * ni);
  double u, v;
  if (a >= 0.0) {
    u = std::sqrt(0.5 * (r + a));
    v = u > 0.0 ? 0.5 * ni / u : 0.0;
  } else {
    v = std::sqrt(0.5 * (r - a));
    u = 0.5 * ni / v;
  }
  const double rs = ((c - u) * (c - u) + v * v) / ((c + u) * (c + u) + v * v);
  const double pr = nr * c, pi = ni * c;
  const double rp =
      ((pr - u) * (pr - u) + (pi - v) * (pi - v)) / ((pr + u) * (pr + u) + (pi + v) * (pi + v));
  return 0.5 * (rs + rp);
}

PairGeometry pair_geometry(const Vec3& sun, const Vec3& obs) {
  PairGeometry g;
  const Vec3 sum = sun + obs;
  const double sum_norm = sum.norm();
  if (!(sum_norm > 0.0)) return g;
  g.beta = std::atan2((sun - obs).norm(), sum_norm);
  g.cos_beta = 0.5 * sum_norm;
  g.half = sum / sum_norm;
  g.valid = true;
  return g;
}

MaterialTerms material_terms(const BeardMaxwell& m, const PairGeometry& g) {
  return {fresnel_reflectance(g.cos_beta, m.n, m.k), std::exp(-2.0 * g.beta / m.psi)};
}

double weighted_reflectance(const BeardMaxwell& m, const PairGeometry& g, const MaterialTerms& t,
                            const Vec3& normal, double ci, double cr) {
  const double q = (normal - g.half).squaredNorm();
  const double cos_n = 1.0 - 0.5 * q;
  const double sin2_n = q - 0.25 * q * q;
  const double theta_n = 2.0 * std::asin(0.5 * std::sqrt(q));
  const double ratio = theta_n / m.omega;
  const double shadow = (1.0 + ratio * t.shadow_exp) / (1.0 + ratio);
  const double specular =
      t.fresnel * m.B * shadow * cos_n / (4.0 * (m.sigma * m.sigma * cos_n * cos_n + sin2_n));
  return specular + (m.rho_d + m.rho_v / (ci + cr)) * ci * cr;
}

double beard_maxwell(const BeardMaxwell& m, const Vec3& normal, const Vec3& sun, const Vec3& obs) {
  const double ci = normal.dot(sun);
  const double cr = normal.dot(obs);
  if (!(ci > 0.0 && cr > 0.0)) return 0.0;
  const PairGeometry g = pair_geometry(sun, obs);
  if (!g.valid) return 0.0;
  return weighted_reflectance(m, g, material_terms(m, g), normal, ci, cr) / (ci * cr);
}

void beard_maxwell_batch(const BeardMaxwell& m, ConstMatrixView normals, const double* sun,
                         const double* obs, std::size_t n, double* out, int threads) {
  parallel_for(
      n, threads,
      [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) {
          const double* nr = normals.row(i);
          out[i] = beard_maxwell(m, Vec3(nr[0], nr[1], nr[2]),
                                 Vec3(sun[3 * i], sun[3 * i + 1], sun[3 * i + 2]),
                                 Vec3(obs[3 * i], obs[3 * i + 1], obs[3 * i + 2]));
        }
      },
      256);
}

MeasurementSet::MeasurementSet(const double* sun, const double* obs, const double* measured,
                               const double* weights, std::size_t n, ResidualSpace space)
    : space_(space) {
  const Vec3 normal(0.0, 0.0, 1.0);
  for (std::size_t v = 0; v < n; ++v) {
    const Vec3 s(sun[3 * v], sun[3 * v + 1], sun[3 * v + 2]);
    const Vec3 o(obs[3 * v], obs[3 * v + 1], obs[3 * v + 2]);
    const PairGeometry g = pair_geometry(s, o);
    const double ci = s.z(), cr = o.z();
    Row r;
    r.lit = g.valid && ci > 0.0 && cr > 0.0;
    r.ci = ci;
    r.cr = cr;
    r.cos_beta = g.cos_beta;
    r.beta = g.beta;
    const double q = (normal - g.half).squaredNorm();
    r.cos_n = 1.0 - 0.5 * q;
    r.sin2_n = q - 0.25 * q * q;
    r.theta_n = 2.0 * std::asin(0.5 * std::sqrt(q));
    r.target =
        space == ResidualSpace::log ? std::log(std::max(measured[v], kLogFloor)) : measured[v];
    r.weight = weights ? weights[v] : 1.0;
    rows_.push_back(r);
  }
}

double MeasurementSet::model(const BeardMaxwell& m, std::size_t v) const {
  const Row& r = rows_[v];
  if (!r.lit) return 0.0;
  const double ratio = r.theta_n / m.omega;
  const double shadow = (1.0 + ratio * std::exp(-2.0 * r.beta / m.psi)) / (1.0 + ratio);
  const double specular = fresnel_reflectance(r.cos_beta, m.n, m.k) * m.B * shadow * r.cos_n /
                          (4.0 * (m.sigma * m.sigma * r.cos_n * r.cos_n + r.sin2_n));
  return specular / (r.ci * r.cr) + m.rho_d + m.rho_v / (r.ci + r.cr);
}

double MeasurementSet::residual(const BeardMaxwell& m) const {
  double total = 0.0;
  for (std::size_t v = 0; v < rows_.size(); ++v) {
    double value = model(m, v);
    if (space_ == ResidualSpace::log) value = std::log(std::max(value, kLogFloor));
    const double d = rows_[v].target - value;
    total += rows_[v].weight * d * d;
  }
  return total;
}

void brdf_residual(const double* params, std::size_t n_sets, const double* sun, const double* obs,
                   const double* measured, const double* weights, std::size_t n_meas,
                   ResidualSpace space, double* out, int threads) {
  // The geometry of every measurement, once for the whole swarm.
  const MeasurementSet set(sun, obs, measured, weights, n_meas, space);
  parallel_for(
      n_sets, threads,
      [&](std::size_t begin, std::size_t end) {
        for (std::size_t p = begin; p < end; ++p)
          out[p] = set.residual(BeardMaxwell::from_array(params + 8 * p));
      },
      1);
}

}  // namespace rsolc
