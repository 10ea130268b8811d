// Self-shadowing of non-convex meshes (docs/physics.md §19): per-facet
// visibility bitmasks over a cube-map grid of body-frame directions, cast
// once with Embree, looked up with bilinear weights inside the kernel.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace rsolc {

// A cube-map grid: 6 faces of n x n cells; each cell's centre is one
// body-frame direction. Face k = 2 * axis + (negative ? 1 : 0); on the faces
// of axis x the cell coordinates run along (y, z), of y along (z, x), of z
// along (x, y).
class DirectionGrid {
 public:
  explicit DirectionGrid(int n);
  int n() const { return n_; }
  std::size_t size() const { return 6 * static_cast<std::size_t>(n_) * n_; }
  // Unit direction of cell k.
  Eigen::Vector3d direction(std::size_t k) const;
  // The four cells around a direction and their bilinear weights (summing
  // to 1), within the face the direction falls on.
  void locate(const Eigen::Vector3d& d, std::uint32_t cell[4], double weight[4]) const;

 private:
  int n_;
};

// Number of sample points per facet (one bit each).
constexpr int kVisibilitySamples = 8;

// Bitmasks, cell-major, grid.size() x n_facets (a sample's few cells then
// hold every facet contiguously): bit s of (k, f) is set when sample point
// s of facet f, moved off the surface along its normal, sees direction k
// without the ray striking the mesh, and the direction is in front of the
// facet. corners: n_facets x 9 (the three vertices of each triangle, m).
std::vector<std::uint8_t> visibility_masks(const double* corners, const double* normals,
                                           std::size_t n_facets, const DirectionGrid& grid,
                                           int threads);

// The masks of one mesh with their grid, for the kernel.
class Visibility {
 public:
  Visibility(const std::uint8_t* masks, std::size_t n_facets, int grid_n);
  const DirectionGrid& grid() const { return grid_; }
  struct Cells {
    std::uint32_t cell[4];
    double weight[4];
  };
  Cells locate(const Eigen::Vector3d& d) const {
    Cells c;
    grid_.locate(d, c.cell, c.weight);
    return c;
  }
  // Share of facet f both lit (sun cells) and seen (observer cells).
  double lit_and_seen(std::size_t f, const Cells& sun, const Cells& obs) const;
  // Share of facet f seen from the observer's direction.
  double seen(std::size_t f, const Cells& obs) const;

 private:
  const std::uint8_t* masks_;
  std::size_t n_facets_;
  DirectionGrid grid_;
};

}  // namespace rsolc
