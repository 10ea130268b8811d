// Branch-free exp and log for vector loops (no libm calls, so the compiler
// vectorises them; elementwise IEEE operations only, so every vector width
// gives the same bits). Relative error below 3e-16 on the ranges used.
#pragma once

#include <cstdint>
#include <cstring>

namespace rsolc::fastmath {

inline double from_bits(std::uint64_t u) {
  double d;
  std::memcpy(&d, &u, sizeof d);
  return d;
}
inline std::uint64_t to_bits(double d) {
  std::uint64_t u;
  std::memcpy(&u, &d, sizeof u);
  return u;
}

// e^x for x in [-708, 709]; below -708 it returns e^-708 (~3e-308), which is
// 0 for every use here.
inline double exp(double x) {
  constexpr double log2e = 1.4426950408889634074;
  constexpr double ln2_hi = 6.93147180369123816490e-01;  // fdlibm's split of ln 2
  constexpr double ln2_lo = 1.90821492927058770002e-10;
  constexpr double shifter = 6755399441055744.0;  // 1.5 * 2^52: rounds to an integer
  x = x < -708.0 ? -708.0 : x;
  const double t = x * log2e + shifter;
  const double k = t - shifter;                    // nearest integer to x / ln 2
  const double r = (x - k * ln2_hi) - k * ln2_lo;  // |r| <= ln2 / 2
  // Taylor series of e^r to r^13 (truncation < 5e-18 for |r| <= 0.347).
  double p = 1.0 / 6227020800.0;
  p = p * r + 1.0 / 479001600.0;
  p = p * r + 1.0 / 39916800.0;
  p = p * r + 1.0 / 3628800.0;
  p = p * r + 1.0 / 362880.0;
  p = p * r + 1.0 / 40320.0;
  p = p * r + 1.0 / 5040.0;
  p = p * r + 1.0 / 720.0;
  p = p * r + 1.0 / 120.0;
  p = p * r + 1.0 / 24.0;
  p = p * r + 1.0 / 6.0;
  p = p * r + 0.5;
  p = p * r + 1.0;
  p = p * r + 1.0;
  // 2^k from the integer held in t's low mantissa bits.
  const std::uint64_t ki = to_bits(t) - to_bits(shifter);
  return p * from_bits((ki + 1023) << 52);
}

// ln x for normal x > 0 (not for 0, subnormals, inf or NaN).
inline double log(double x) {
  constexpr double ln2_hi = 6.93147180369123816490e-01;
  constexpr double ln2_lo = 1.90821492927058770002e-10;
  constexpr double sqrt2 = 1.41421356237309504880;
  const std::uint64_t bits = to_bits(x);
  // x = m 2^e with m in [1, 2); the biased exponent is turned into a double
  // through the mantissa of 2^52 (no integer-to-double conversion needed).
  const double biased = from_bits((bits >> 52) | 0x4330000000000000ULL) - 4503599627370496.0;
  double m = from_bits((bits & 0x000FFFFFFFFFFFFFULL) | 0x3FF0000000000000ULL);
  double e = biased - 1023.0;
  const bool big = m > sqrt2;  // keep m in [sqrt(1/2), sqrt(2))
  m = big ? 0.5 * m : m;
  e = big ? e + 1.0 : e;
  const double f = m - 1.0;
  const double s = f / (2.0 + f);  // |s| <= 0.1716
  const double s2 = s * s;
  // ln m = 2 atanh s = 2 (s + s^3/3 + ... + s^23/23), truncation < 1e-18.
  double p = 1.0 / 23.0;
  p = p * s2 + 1.0 / 21.0;
  p = p * s2 + 1.0 / 19.0;
  p = p * s2 + 1.0 / 17.0;
  p = p * s2 + 1.0 / 15.0;
  p = p * s2 + 1.0 / 13.0;
  p = p * s2 + 1.0 / 11.0;
  p = p * s2 + 1.0 / 9.0;
  p = p * s2 + 1.0 / 7.0;
  p = p * s2 + 1.0 / 5.0;
  p = p * s2 + 1.0 / 3.0;
  const double ln_m = 2.0 * s + 2.0 * s * s2 * p;
  return e * ln2_hi + (ln_m + e * ln2_lo);
}

}  // namespace rsolc::fastmath
