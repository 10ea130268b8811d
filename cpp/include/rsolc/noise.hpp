// The project's one random-number scheme and the noise/digitisation step
// (Eq. 26–27; docs/physics.md §6). A curve's noise depends only on
// (seed, curve_index) and the sample's position.
#pragma once

#include <cstddef>
#include <cstdint>

namespace rsolc {

std::uint64_t splitmix64(std::uint64_t x);

class CounterRng {
 public:
  CounterRng(std::uint64_t seed, std::uint64_t curve_index);
  // Uniform in (0, 1) for counter i.
  double uniform(std::uint64_t i) const;
  // Standard normal number j (Box–Muller on counters 2j and 2j+1).
  double normal(std::uint64_t j) const;

 private:
  std::uint64_t key_;
};

// n_curves x n_samples: signal_e = mean + sqrt(var) z; counts per Eq. 27.
// Curve c uses curve index first_curve_index + c. signal_e may be null.
void digital_counts(const double* mean, const double* variance, std::size_t n_curves,
                    std::size_t n_samples, std::uint64_t seed, std::uint64_t first_curve_index,
                    double full_well_e, int adc_bits, double* signal_e, std::int64_t* counts,
                    int threads);

}  // namespace rsolc
