#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "rsolc/lightcurve.hpp"

using rsolc::BeardMaxwell;
using rsolc::Vec3;

namespace {

const BeardMaxwell kPaint{1.99, 1.63, 0.15, 0.02, 0.06, 0.06, 0.02, 0.08};
const BeardMaxwell kMetal{3.75, 4.47, 0.15, 0.13, 0.04, 0.01, 0.004, 0.003};

struct Random {
  std::mt19937_64 gen{42};
  Vec3 unit() {
    std::normal_distribution<double> g;
    Vec3 v(g(gen), g(gen), g(gen));
    return v.normalized();
  }
};

}  // namespace

TEST(Kernel, MatchesPerFacetSumAndIsThreadInvariant) {
  Random rnd;
  const std::size_t F = 57, N = 300;
  std::vector<double> normals(3 * F), areas(F);
  std::vector<int> mat(F);
  for (std::size_t j = 0; j < F; ++j) {
    const Vec3 n = rnd.unit();
    for (int c = 0; c < 3; ++c) normals[3 * j + c] = n[c];
    areas[j] = 0.001 * (1 + j % 7);
    mat[j] = static_cast<int>((j * 5) % 2);
  }
  std::vector<double> sun(3 * N), obs(3 * N);
  for (std::size_t i = 0; i < N; ++i) {
    const Vec3 s = rnd.unit(), o = rnd.unit();
    for (int c = 0; c < 3; ++c) {
      sun[3 * i + c] = s[c];
      obs[3 * i + c] = o[c];
    }
  }
  std::vector<double> materials;
  for (const auto& m : {kPaint, kMetal}) {
    const auto a = m.to_array();
    materials.insert(materials.end(), a.begin(), a.end());
  }
  rsolc::FacetTable table(normals.data(), areas.data(), mat.data(), F, 2);
  rsolc::KernelBatch batch;
  batch.materials = materials.data();
  batch.sun = sun.data();
  batch.observer = obs.data();
  batch.n_samples = N;
  std::vector<double> i1(N), i2(N), area1(2 * N), area2(2 * N), proj(N);
  rsolc::reflected_intensity(table, batch, {i1.data(), area1.data(), proj.data()}, 1);
  rsolc::reflected_intensity(table, batch, {i2.data(), area2.data(), nullptr}, 2);
  for (std::size_t i = 0; i < N; ++i) {
    EXPECT_EQ(i1[i], i2[i]);  // bit-identical
    EXPECT_EQ(area1[2 * i], area2[2 * i]);
    const Vec3 s(sun[3 * i], sun[3 * i + 1], sun[3 * i + 2]);
    const Vec3 o(obs[3 * i], obs[3 * i + 1], obs[3 * i + 2]);
    double expect = 0.0, expect_area[2] = {0, 0}, expect_proj = 0.0;
    for (std::size_t j = 0; j < F; ++j) {
      const Vec3 n(normals[3 * j], normals[3 * j + 1], normals[3 * j + 2]);
      const double ci = n.dot(s), cr = n.dot(o);
      if (cr > 0) expect_proj += areas[j] * cr;
      if (ci <= 0 || cr <= 0) continue;
      const BeardMaxwell& m = mat[j] == 0 ? kPaint : kMetal;
      expect += areas[j] * rsolc::beard_maxwell(m, n, s, o) * ci * cr;
      expect_area[mat[j]] += areas[j] * ci * cr;
    }
    EXPECT_NEAR(i1[i], expect, 1e-12 * std::max(1e-12, expect));
    EXPECT_NEAR(area1[2 * i], expect_area[0], 1e-15);
    EXPECT_NEAR(area1[2 * i + 1], expect_area[1], 1e-15);
    EXPECT_NEAR(proj[i], expect_proj, 1e-15);
  }
}

TEST(Kernel, BatchOfParameterSetsSharesGeometry) {
  const double normals[3] = {0, 0, 1}, areas[1] = {0.01};
  const int mat[1] = {0};
  rsolc::FacetTable table(normals, areas, mat, 1, 1);
  const double sun[3] = {0, 0.3, std::sqrt(0.91)}, obs[3] = {0.2, -0.1, std::sqrt(0.95)};
  std::vector<double> materials;
  for (const auto& m : {kPaint, kMetal}) {
    const auto a = m.to_array();
    materials.insert(materials.end(), a.begin(), a.end());
  }
  rsolc::KernelBatch batch;
  batch.materials = materials.data();
  batch.materials_stride = 8;
  batch.sun = sun;
  batch.observer = obs;
  batch.geometry_stride = 0;
  batch.n_sets = 2;
  batch.n_samples = 1;
  double out[2];
  rsolc::reflected_intensity(table, batch, {out, nullptr, nullptr}, 2);
  const Vec3 n(0, 0, 1), s(sun[0], sun[1], sun[2]), o(obs[0], obs[1], obs[2]);
  EXPECT_NEAR(out[0], 0.01 * rsolc::beard_maxwell(kPaint, n, s, o) * s.z() * o.z(), 1e-16);
  EXPECT_NEAR(out[1], 0.01 * rsolc::beard_maxwell(kMetal, n, s, o) * s.z() * o.z(), 1e-16);
}

TEST(Kernel, MagnitudeOfKnownIntensity) {
  // I / R^2 = 1e-10 is 25 magnitudes fainter than the Sun.
  EXPECT_NEAR(rsolc::apparent_magnitude(1e-10 * 1e12, 1e6), -26.74 + 25.0, 1e-12);
  EXPECT_TRUE(std::isinf(rsolc::apparent_magnitude(0.0, 1e6)));
}
