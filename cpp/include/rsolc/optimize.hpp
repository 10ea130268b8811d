// Bounded local refinement with NLopt's LN_PRAXIS (Brent's principal-axis
// form of Powell's method) on objectives defined by the engine.
#pragma once

#include <cstddef>
#include <functional>
#include <vector>

#include "rsolc/brdf.hpp"

namespace rsolc {

struct RefineResult {
  std::vector<double> x;
  double value = 0.0;
  int evaluations = 0;
  int status = 0;  // nlopt::result
};

struct RefineOptions {
  double xtol_rel = 1e-8;
  double ftol_rel = 1e-12;
  int max_evaluations = 20000;
  // PRAXIS takes random steps when it stalls; NLopt's generator is seeded
  // with this before each run, so a refinement repeats exactly.
  unsigned long seed = 0;
};

// Minimises f over the box [lower, upper]. PRAXIS is unconstrained, so the
// search runs in u with x = lo + (hi - lo)(1 + sin u)/2, which keeps every
// trial inside the box without the +inf walls NLopt would otherwise use.
RefineResult refine_praxis(const std::function<double(const double*)>& f,
                           const std::vector<double>& x0, const std::vector<double>& lower,
                           const std::vector<double>& upper, const RefineOptions& options);

// Eq. 8 refinement of one Beard–Maxwell parameter set. Entries flagged in
// log_scale (empty: none) are searched in log10 between their bounds.
RefineResult refine_beard_maxwell(const std::vector<double>& x0, const std::vector<double>& lower,
                                  const std::vector<double>& upper, const double* sun,
                                  const double* obs, const double* measured, const double* weights,
                                  std::size_t n_meas, ResidualSpace space,
                                  const RefineOptions& options,
                                  const std::vector<bool>& log_scale = {});

}  // namespace rsolc
