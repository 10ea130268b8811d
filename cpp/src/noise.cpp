#include "rsolc/noise.hpp"

#include <algorithm>
#include <cmath>

#include "rsolc/parallel.hpp"
#include "rsolc/types.hpp"

namespace rsolc {

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

CounterRng::CounterRng(std::uint64_t seed, std::uint64_t curve_index)
    : key_(splitmix64(splitmix64(seed) ^ curve_index)) {}

double CounterRng::uniform(std::uint64_t i) const {
  const std::uint64_t bits = splitmix64(key_ ^ splitmix64(i));
  return (static_cast<double>(bits >> 11) + 0.5) * 0x1.0p-53;
}

double CounterRng::normal(std::uint64_t j) const {
  constexpr double two_pi = 6.283185307179586476925;
  const double u1 = uniform(2 * j);
  const double u2 = uniform(2 * j + 1);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(two_pi * u2);
}

void digital_counts(const double* mean, const double* variance, std::size_t n_curves,
                    std::size_t n_samples, std::uint64_t seed, std::uint64_t first_curve_index,
                    double full_well_e, int adc_bits, double* signal_e, std::int64_t* counts,
                    int threads) {
  require(full_well_e > 0.0, "full_well_e must be > 0");
  require(adc_bits >= 1 && adc_bits <= 32, "adc_bits must be in 1..32");
  const double levels = std::ldexp(1.0, adc_bits);
  const double top = levels - 1.0;
  const double gain = levels / full_well_e;
  parallel_for(
      n_curves, threads,
      [&](std::size_t begin, std::size_t end) {
        for (std::size_t c = begin; c < end; ++c) {
          const CounterRng rng(seed, first_curve_index + c);
          for (std::size_t j = 0; j < n_samples; ++j) {
            const std::size_t i = c * n_samples + j;
            const double s = mean[i] + std::sqrt(std::max(0.0, variance[i])) * rng.normal(j);
            if (signal_e) signal_e[i] = s;
            counts[i] = static_cast<std::int64_t>(std::clamp(std::floor(s * gain), 0.0, top));
          }
        }
      },
      1);
}

}  // namespace rsolc
