#include "rsolc/visibility.hpp"

#include <gtest/gtest.h>

#include <array>
#include <vector>

namespace {

// Two triangles per face of the unit cube [0, 1]^3, outward winding.
std::vector<double> cube_corners(std::vector<double>& normals, double shift_x = 0.0) {
  const std::array<std::array<int, 3>, 6> face{
      {{0, 1, 2}, {0, 2, 1}, {1, 2, 0}, {1, 0, 2}, {2, 0, 1}, {2, 1, 0}}};
  std::vector<double> corners;
  for (int f = 0; f < 6; ++f) {
    const int axis = face[f][0], a = face[f][1], b = face[f][2];
    const double fixed = (f % 2 == 0) ? 1.0 : 0.0;
    const double quad[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    const int tris[2][3] = {{0, 1, 2}, {0, 2, 3}};
    for (const auto& t : tris) {
      for (int k : t) {
        double p[3];
        p[axis] = fixed;
        p[a] = quad[k][0];
        p[b] = quad[k][1];
        p[0] += shift_x;
        corners.insert(corners.end(), p, p + 3);
      }
      double n[3] = {0, 0, 0};
      n[axis] = (f % 2 == 0) ? 1.0 : -1.0;
      normals.insert(normals.end(), n, n + 3);
    }
  }
  return corners;
}

TEST(DirectionGrid, LocatesEachCellCentreOnItself) {
  const rsolc::DirectionGrid grid(7);
  ASSERT_EQ(grid.size(), 6u * 49u);
  for (std::size_t k = 0; k < grid.size(); ++k) {
    std::uint32_t cell[4];
    double w[4];
    grid.locate(grid.direction(k), cell, w);
    double total = 0.0, at_k = 0.0;
    for (int i = 0; i < 4; ++i) {
      total += w[i];
      if (cell[i] == k) at_k += w[i];
    }
    EXPECT_NEAR(total, 1.0, 1e-12);
    EXPECT_NEAR(at_k, 1.0, 1e-9) << "cell " << k;
  }
}

TEST(Visibility, AConvexBodyHidesNothingFromItself) {
  std::vector<double> normals;
  const std::vector<double> corners = cube_corners(normals);
  const rsolc::DirectionGrid grid(9);
  const auto masks = rsolc::visibility_masks(corners.data(), normals.data(), 12, grid, 1);
  for (std::uint8_t m : masks) ASSERT_EQ(m, 0xFF);
}

TEST(Visibility, ASecondCubeShadowsTheFirstAlongTheLineBetweenThem) {
  std::vector<double> normals;
  std::vector<double> corners = cube_corners(normals);
  const std::vector<double> other = cube_corners(normals, 2.0);  // [2, 3] x [0, 1]^2
  corners.insert(corners.end(), other.begin(), other.end());
  const rsolc::DirectionGrid grid(9);  // odd: a cell centre on +x exactly
  const auto masks = rsolc::visibility_masks(corners.data(), normals.data(), 24, grid, 1);
  // Cell (4, 4) of face +x is the direction +x; the first cube's +x face
  // (triangles 0, 1) looks straight at the second cube: every point blocked.
  const std::size_t plus_x = 4 * 9 + 4;
  EXPECT_EQ(grid.direction(plus_x).x(), 1.0);
  for (std::size_t f : {0u, 1u}) EXPECT_EQ(masks[plus_x * 24 + f], 0);
  // The second cube's +x face sees nothing in the way.
  for (std::size_t f : {12u, 13u}) EXPECT_EQ(masks[plus_x * 24 + f], 0xFF);
  rsolc::Visibility vis(masks.data(), 24, 9);
  const auto cells = vis.locate(Eigen::Vector3d(1.0, 0.0, 0.0));
  EXPECT_EQ(vis.lit_and_seen(0, cells, cells), 0.0);
  EXPECT_EQ(vis.lit_and_seen(12, cells, cells), 1.0);
  EXPECT_EQ(vis.seen(12, cells), 1.0);
}

}  // namespace
