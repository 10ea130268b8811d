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

TEST(Kernel, ParallelFacetsMergeExactly) {
  // Six copies of two normals (split panels) against one facet each with the
  // summed area.
  const double n1[3] = {0.0, 0.6, 0.8}, n2[3] = {1.0, 0.0, 0.0};
  std::vector<double> normals, areas;
  std::vector<int> mat;
  for (int c = 0; c < 6; ++c) {
    const double* n = c % 2 ? n2 : n1;
    normals.insert(normals.end(), n, n + 3);
    areas.push_back(0.001 * (c + 1));
    mat.push_back(0);
  }
  const double merged_normals[6] = {0.0, 0.6, 0.8, 1.0, 0.0, 0.0};
  const double merged_areas[2] = {0.001 * (1 + 3 + 5), 0.001 * (2 + 4 + 6)};
  const int merged_mat[2] = {0, 0};
  rsolc::FacetTable split(normals.data(), areas.data(), mat.data(), 6, 1);
  rsolc::FacetTable unmerged(normals.data(), areas.data(), mat.data(), 6, 1, false);
  rsolc::FacetTable whole(merged_normals, merged_areas, merged_mat, 2, 1);
  EXPECT_EQ(split.n_facets(), 2u);
  EXPECT_EQ(split.n_input_facets(), 6u);
  EXPECT_EQ(unmerged.n_facets(), 6u);
  const auto p = kPaint.to_array();
  const double sun[6] = {0.3, 0.5, std::sqrt(1 - 0.34), 0.9, 0.1, std::sqrt(1 - 0.82)};
  const double obs[6] = {0.6, 0.1, std::sqrt(1 - 0.37), 0.2, 0.7, std::sqrt(1 - 0.53)};
  rsolc::KernelBatch batch;
  batch.materials = p.data();
  batch.sun = sun;
  batch.observer = obs;
  batch.n_samples = 2;
  double a[2], b[2], c[2];
  rsolc::reflected_intensity(split, batch, {a, nullptr, nullptr}, 1);
  rsolc::reflected_intensity(unmerged, batch, {b, nullptr, nullptr}, 1);
  rsolc::reflected_intensity(whole, batch, {c, nullptr, nullptr}, 1);
  for (int i = 0; i < 2; ++i) {
    EXPECT_GT(a[i], 0.0);
    EXPECT_NEAR(a[i], b[i], 1e-14 * b[i]);
    EXPECT_EQ(a[i], c[i]);
  }
}
