#include "rsolc/optimize.hpp"

#include <algorithm>
#include <cmath>
#include <nlopt.hpp>

#include "rsolc/types.hpp"

namespace rsolc {

namespace {

struct BoxMap {
  std::vector<double> lo, hi;
  double to_x(double u, std::size_t i) const {
    return lo[i] + (hi[i] - lo[i]) * 0.5 * (1.0 + std::sin(u));
  }
  double to_u(double x, std::size_t i) const {
    if (hi[i] == lo[i]) return 0.0;
    const double t = std::clamp(2.0 * (x - lo[i]) / (hi[i] - lo[i]) - 1.0, -1.0, 1.0);
    return std::asin(t);
  }
};

}  // namespace

RefineResult refine_praxis(const std::function<double(const double*)>& f,
                           const std::vector<double>& x0, const std::vector<double>& lower,
                           const std::vector<double>& upper, const RefineOptions& options) {
  const std::size_t n = x0.size();
  require(n > 0, "refinement needs at least one parameter");
  require(lower.size() == n && upper.size() == n, "bounds must have one entry per parameter");
  for (std::size_t i = 0; i < n; ++i) {
    require(std::isfinite(lower[i]) && std::isfinite(upper[i]) && lower[i] <= upper[i],
            "bound " + std::to_string(i) + " must satisfy finite lower <= upper");
    require(x0[i] >= lower[i] && x0[i] <= upper[i],
            "start value " + std::to_string(i) + " lies outside its bounds");
  }
  BoxMap map{lower, upper};
  std::vector<double> x(n);
  RefineResult result;
  auto objective = [&](const std::vector<double>& u) {
    for (std::size_t i = 0; i < n; ++i) x[i] = map.to_x(u[i], i);
    ++result.evaluations;
    return f(x.data());
  };
  using Obj = decltype(objective);
  nlopt::opt opt(nlopt::LN_PRAXIS, static_cast<unsigned>(n));
  opt.set_min_objective([](const std::vector<double>& u, std::vector<double>&,
                           void* data) { return (*static_cast<Obj*>(data))(u); },
                        &objective);
  opt.set_xtol_rel(options.xtol_rel);
  opt.set_ftol_rel(options.ftol_rel);
  opt.set_maxeval(options.max_evaluations);
  // Steps in u are angles: a quarter turn spans half the box.
  opt.set_initial_step(0.3);
  std::vector<double> u(n);
  for (std::size_t i = 0; i < n; ++i) u[i] = map.to_u(x0[i], i);
  const double best = f(x0.data());
  double value = best;
  nlopt::srand(options.seed);
  try {
    result.status = static_cast<int>(opt.optimize(u, value));
  } catch (const nlopt::roundoff_limited&) {
    // PRAXIS reports round-off once it cannot improve; u holds its best point.
    result.status = static_cast<int>(nlopt::ROUNDOFF_LIMITED);
  }
  result.x.resize(n);
  for (std::size_t i = 0; i < n; ++i) result.x[i] = map.to_x(u[i], i);
  result.value = f(result.x.data());
  if (!(value <= best)) {  // never return worse than the start
    result.x = x0;
    result.value = best;
  }
  return result;
}

RefineResult refine_beard_maxwell(const std::vector<double>& x0, const std::vector<double>& lower,
                                  const std::vector<double>& upper, const double* sun,
                                  const double* obs, const double* measured, const double* weights,
                                  std::size_t n_meas, ResidualSpace space,
                                  const RefineOptions& options,
                                  const std::vector<bool>& log_scale) {
  const std::size_t n = BeardMaxwell::kParameters;
  require(x0.size() == n,
          "a Beard–Maxwell parameter set has 8 entries, got " + std::to_string(x0.size()));
  require(log_scale.empty() || log_scale.size() == n, "log_scale needs 8 entries");
  // Parameters spanning decades (sigma, B) are searched in log10.
  auto is_log = [&](std::size_t i) { return !log_scale.empty() && log_scale[i]; };
  std::vector<double> v0(n), lo(n), hi(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (is_log(i)) {
      require(lower[i] > 0.0 && x0[i] > 0.0,
              "a log-scaled parameter needs a lower bound and start > 0 (parameter " +
                  std::to_string(i) + ")");
      v0[i] = std::log10(x0[i]);
      lo[i] = std::log10(lower[i]);
      hi[i] = std::log10(upper[i]);
    } else {
      v0[i] = x0[i];
      lo[i] = lower[i];
      hi[i] = upper[i];
    }
  }
  const MeasurementSet set(sun, obs, measured, weights, n_meas, space);
  auto to_params = [&](const double* v) {
    double p[8];
    for (std::size_t i = 0; i < n; ++i) p[i] = is_log(i) ? std::pow(10.0, v[i]) : v[i];
    return BeardMaxwell::from_array(p);
  };
  RefineResult r = refine_praxis([&](const double* v) { return set.residual(to_params(v)); }, v0,
                                 lo, hi, options);
  const auto best = to_params(r.x.data()).to_array();
  r.x.assign(best.begin(), best.end());
  return r;
}

}  // namespace rsolc
