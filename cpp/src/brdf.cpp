#include "rsolc/brdf.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "fastmath.hpp"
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

namespace {

// R_f(beta) for n*^2 = nr + i ni (nr = n^2 - k^2, ni = 2nk >= 0), in real
// arithmetic and without branches (used in vector loops). w = sqrt(n*^2 -
// sin^2 beta) = u + iv on the principal branch: with z = a + i ni,
// t = sqrt((|z| + |a|)/2) is u when a >= 0 and v otherwise, and the other
// root is ni / (2t), each where it is stable.
inline double fresnel_from_index(double c, double sin2, double nr, double ni) {
  const double a = nr - sin2;
  const double r = std::sqrt(a * a + ni * ni);
  const double t = std::sqrt(0.5 * (r + std::abs(a)));
  const double other = t > 0.0 ? 0.5 * ni / t : 0.0;
  const bool pos = a >= 0.0;
  const double u = pos ? t : other;
  const double v = pos ? other : t;
  const double pr = nr * c, pi = ni * c;
  const double rs_num = (c - u) * (c - u) + v * v;
  const double rs_den = (c + u) * (c + u) + v * v;
  const double rp_num = (pr - u) * (pr - u) + (pi - v) * (pi - v);
  const double rp_den = (pr + u) * (pr + u) + (pi + v) * (pi + v);
  return 0.5 * (rs_num * rp_den + rp_num * rs_den) / (rs_den * rp_den);
}

}  // namespace

double fresnel_reflectance(double cos_beta, double n, double k) {
  return fresnel_from_index(cos_beta, std::max(0.0, 1.0 - cos_beta * cos_beta), n * n - k * k,
                            2.0 * n * k);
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
  auto resize = [n](std::vector<double>& v) { v.assign(n, 0.0); };
  for (auto* v : {&lit_, &inv_cc_, &inv_sum_, &cos_beta_, &sin2_beta_, &two_beta_, &theta_n_,
                  &cos_n_, &cos2_n_, &sin2_n_, &target_, &weight_})
    resize(*v);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 s(sun[3 * i], sun[3 * i + 1], sun[3 * i + 2]);
    const Vec3 o(obs[3 * i], obs[3 * i + 1], obs[3 * i + 2]);
    const PairGeometry g = pair_geometry(s, o);
    const double ci = s.z(), cr = o.z();
    const bool lit = g.valid && ci > 0.0 && cr > 0.0;
    const double q = (normal - g.half).squaredNorm();
    const double cos_n = 1.0 - 0.5 * q;
    lit_[i] = lit ? 1.0 : 0.0;
    // Unlit rows get harmless finite values; their model is masked to 0.
    inv_cc_[i] = lit ? 1.0 / (ci * cr) : 0.0;
    inv_sum_[i] = lit ? 1.0 / (ci + cr) : 0.0;
    cos_beta_[i] = g.cos_beta;
    sin2_beta_[i] = std::max(0.0, 1.0 - g.cos_beta * g.cos_beta);
    two_beta_[i] = 2.0 * g.beta;
    theta_n_[i] = 2.0 * std::asin(0.5 * std::sqrt(q));
    cos_n_[i] = cos_n;
    cos2_n_[i] = cos_n * cos_n;
    sin2_n_[i] = q - 0.25 * q * q;
    target_[i] =
        space == ResidualSpace::log ? std::log(std::max(measured[i], kLogFloor)) : measured[i];
    weight_[i] = weights ? weights[i] : 1.0;
  }
}

namespace {

// The geometry columns of a MeasurementSet, as plain pointers.
struct Columns {
  const double *lit, *inv_cc, *inv_sum, *cos_beta, *sin2_beta, *two_beta, *theta_n, *cos_n, *cos2_n,
      *sin2_n, *target, *weight;
};

// Mode 0: rho; 1: w (target - rho)^2; 2: w (target - ln max(rho, floor))^2.
template <int Mode>
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
__attribute__((target_clones("avx2", "default")))
#endif
void evaluate_rows(const BeardMaxwell& m, const Columns& c, std::size_t n, double* out) {
  const double nr = m.n * m.n - m.k * m.k, ni = 2.0 * m.n * m.k;
  const double inv_omega = 1.0 / m.omega, inv_psi = 1.0 / m.psi;
  const double sigma2 = m.sigma * m.sigma, quarter_b = 0.25 * m.B;
  const double rho_d = m.rho_d, rho_v = m.rho_v;
#pragma omp simd
  for (std::size_t i = 0; i < n; ++i) {
    const double fresnel = fresnel_from_index(c.cos_beta[i], c.sin2_beta[i], nr, ni);
    const double ratio = c.theta_n[i] * inv_omega;
    const double e = fastmath::exp(-c.two_beta[i] * inv_psi);
    // R_f B S cos(theta_n) / (4 (sigma^2 cos^2 + sin^2)) / (ci cr), one division.
    const double spec = fresnel * quarter_b * c.cos_n[i] * (1.0 + ratio * e) * c.inv_cc[i] /
                        ((sigma2 * c.cos2_n[i] + c.sin2_n[i]) * (1.0 + ratio));
    const double rho = c.lit[i] * (spec + rho_d + rho_v * c.inv_sum[i]);
    if constexpr (Mode == 0) {
      out[i] = rho;
    } else if constexpr (Mode == 1) {
      const double d = c.target[i] - rho;
      out[i] = c.weight[i] * d * d;
    } else {
      const double d = c.target[i] - fastmath::log(rho > kLogFloor ? rho : kLogFloor);
      out[i] = c.weight[i] * d * d;
    }
  }
}

}  // namespace

void MeasurementSet::evaluate(const BeardMaxwell& m, double* out, bool squared_residual) const {
  const Columns c{lit_.data(),       inv_cc_.data(),   inv_sum_.data(), cos_beta_.data(),
                  sin2_beta_.data(), two_beta_.data(), theta_n_.data(), cos_n_.data(),
                  cos2_n_.data(),    sin2_n_.data(),   target_.data(),  weight_.data()};
  if (!squared_residual)
    evaluate_rows<0>(m, c, size(), out);
  else if (space_ == ResidualSpace::log)
    evaluate_rows<2>(m, c, size(), out);
  else
    evaluate_rows<1>(m, c, size(), out);
}

double MeasurementSet::model(const BeardMaxwell& m, std::size_t row) const {
  std::vector<double> all(size());
  evaluate(m, all.data(), false);
  return all[row];
}

double MeasurementSet::residual(const BeardMaxwell& m) const {
  thread_local std::vector<double> terms;
  terms.resize(size());
  evaluate(m, terms.data(), true);
  double total = 0.0;  // in row order: the same on every machine
  for (double t : terms) total += t;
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
