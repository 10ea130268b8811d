#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "rsolc/noise.hpp"

TEST(CounterRng, DependsOnlyOnSeedCurveAndCounter) {
  const rsolc::CounterRng a(7, 3), b(7, 3), c(7, 4), d(8, 3);
  EXPECT_EQ(a.normal(11), b.normal(11));
  EXPECT_NE(a.normal(11), c.normal(11));
  EXPECT_NE(a.normal(11), d.normal(11));
  for (std::uint64_t i = 0; i < 1000; ++i) {
    const double u = a.uniform(i);
    EXPECT_GT(u, 0.0);
    EXPECT_LT(u, 1.0);
  }
}

TEST(Noise, SampleMeanAndVarianceWithinThreeSigma) {
  const std::size_t n = 100000;
  const double mu = 5000.0, var = 4.0e4;  // electrons, electrons^2
  std::vector<double> mean(n, mu), variance(n, var), signal(n);
  std::vector<std::int64_t> counts(n);
  rsolc::digital_counts(mean.data(), variance.data(), 1, n, 2024, 0, 65536.0, 16, signal.data(),
                        counts.data(), 2);
  double m = 0, m2 = 0;
  for (double s : signal) m += s;
  m /= n;
  for (double s : signal) m2 += (s - m) * (s - m);
  const double v = m2 / (n - 1);
  EXPECT_NEAR(m, mu, 3.0 * std::sqrt(var / n));
  // Var of the sample variance of a normal: 2 sigma^4 / (n - 1).
  EXPECT_NEAR(v, var, 3.0 * std::sqrt(2.0 * var * var / (n - 1)));
  // With 1 e-/count, counts are the truncated signal.
  for (std::size_t i = 0; i < 100; ++i)
    EXPECT_EQ(counts[i], static_cast<std::int64_t>(std::floor(signal[i])));
}

TEST(Noise, CountsAreClampedToTheAdcRange) {
  const double mean[3] = {-50.0, 1e9, 100.0}, variance[3] = {0.0, 0.0, 0.0};
  std::int64_t counts[3];
  rsolc::digital_counts(mean, variance, 1, 3, 1, 0, 1000.0, 8, nullptr, counts, 1);
  EXPECT_EQ(counts[0], 0);
  EXPECT_EQ(counts[1], 255);
  EXPECT_EQ(counts[2], 25);  // int(100 * 256 / 1000)
}

TEST(Noise, IdenticalForOneAndTwoThreads) {
  const std::size_t curves = 9, samples = 131;
  std::vector<double> mean(curves * samples), variance(curves * samples);
  for (std::size_t i = 0; i < mean.size(); ++i) {
    mean[i] = 100.0 + i;
    variance[i] = 10.0 + 0.5 * i;
  }
  std::vector<std::int64_t> c1(mean.size()), c2(mean.size());
  std::vector<double> s1(mean.size()), s2(mean.size());
  rsolc::digital_counts(mean.data(), variance.data(), curves, samples, 5, 100, 5e4, 12, s1.data(),
                        c1.data(), 1);
  rsolc::digital_counts(mean.data(), variance.data(), curves, samples, 5, 100, 5e4, 12, s2.data(),
                        c2.data(), 2);
  EXPECT_EQ(s1, s2);
  EXPECT_EQ(c1, c2);
  // Curve 3 of this batch is curve index 103 whatever the batch it sits in.
  std::vector<double> single(samples);
  std::vector<std::int64_t> cs(samples);
  rsolc::digital_counts(mean.data() + 3 * samples, variance.data() + 3 * samples, 1, samples, 5,
                        103, 5e4, 12, single.data(), cs.data(), 1);
  for (std::size_t j = 0; j < samples; ++j) EXPECT_EQ(single[j], s1[3 * samples + j]);
}
