#include "rsolc/visibility.hpp"

#include <embree3/rtcore.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "rsolc/parallel.hpp"
#include "rsolc/types.hpp"

namespace rsolc {

namespace {

// Axes along which the cell coordinates (u, v) run on the faces of each axis.
constexpr std::array<std::array<int, 2>, 3> kFaceAxes{{{1, 2}, {2, 0}, {0, 1}}};

// Barycentric coordinates of the sample points: the centroids of the four
// midpoint sub-triangles, the centroid, and the points halfway from the
// centroid to each vertex (every region of the triangle has a point).
constexpr std::array<std::array<double, 3>, kVisibilitySamples> kSamples{{
    {4.0 / 6.0, 1.0 / 6.0, 1.0 / 6.0},
    {1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0},
    {1.0 / 6.0, 1.0 / 6.0, 4.0 / 6.0},
    {1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0},
    {2.0 / 3.0, 1.0 / 6.0, 1.0 / 6.0},
    {1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0},
    {1.0 / 6.0, 1.0 / 6.0, 2.0 / 3.0},
    {1.0 / 2.0, 1.0 / 4.0, 1.0 / 4.0},
}};

struct Device {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  ~Device() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

}  // namespace

DirectionGrid::DirectionGrid(int n) : n_(n) {
  require(n >= 2 && n <= 512, "the direction grid needs 2..512 cells a side");
}

Eigen::Vector3d DirectionGrid::direction(std::size_t k) const {
  const std::size_t per_face = static_cast<std::size_t>(n_) * n_;
  const std::size_t face = k / per_face;
  const std::size_t rest = k % per_face;
  const int axis = static_cast<int>(face / 2);
  const double sign = (face % 2) ? -1.0 : 1.0;
  const double u = 2.0 * (static_cast<double>(rest / n_) + 0.5) / n_ - 1.0;
  const double v = 2.0 * (static_cast<double>(rest % n_) + 0.5) / n_ - 1.0;
  Eigen::Vector3d d = Eigen::Vector3d::Zero();
  d[axis] = sign;
  d[kFaceAxes[axis][0]] = u;
  d[kFaceAxes[axis][1]] = v;
  return d.normalized();
}

void DirectionGrid::locate(const Eigen::Vector3d& d, std::uint32_t cell[4],
                           double weight[4]) const {
  int axis = 0;
  if (std::abs(d[1]) > std::abs(d[axis])) axis = 1;
  if (std::abs(d[2]) > std::abs(d[axis])) axis = 2;
  const double major = std::abs(d[axis]);
  const std::size_t face = 2 * static_cast<std::size_t>(axis) + (d[axis] < 0.0 ? 1 : 0);
  const double u = d[kFaceAxes[axis][0]] / major, v = d[kFaceAxes[axis][1]] / major;
  // Continuous cell coordinates: cell i has its centre at i.
  const double x = 0.5 * (u + 1.0) * n_ - 0.5, y = 0.5 * (v + 1.0) * n_ - 0.5;
  const int i0 = std::clamp(static_cast<int>(std::floor(x)), 0, n_ - 2);
  const int j0 = std::clamp(static_cast<int>(std::floor(y)), 0, n_ - 2);
  const double fx = std::clamp(x - i0, 0.0, 1.0), fy = std::clamp(y - j0, 0.0, 1.0);
  const std::size_t base = face * static_cast<std::size_t>(n_) * n_;
  auto at = [&](int i, int j) { return static_cast<std::uint32_t>(base + i * n_ + j); };
  cell[0] = at(i0, j0);
  cell[1] = at(i0 + 1, j0);
  cell[2] = at(i0, j0 + 1);
  cell[3] = at(i0 + 1, j0 + 1);
  weight[0] = (1.0 - fx) * (1.0 - fy);
  weight[1] = fx * (1.0 - fy);
  weight[2] = (1.0 - fx) * fy;
  weight[3] = fx * fy;
}

std::vector<std::uint8_t> visibility_masks(const double* corners, const double* normals,
                                           std::size_t n_facets, const DirectionGrid& grid,
                                           int threads) {
  require(n_facets > 0, "self-shadowing needs a mesh with facets");
  Device dev;
  dev.device = rtcNewDevice(nullptr);
  if (!dev.device) throw std::runtime_error("cannot create an Embree device");
  dev.scene = rtcNewScene(dev.device);
  RTCGeometry geom = rtcNewGeometry(dev.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), 3 * n_facets));
  auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), n_facets));
  double extent = 0.0;
  for (std::size_t i = 0; i < 9 * n_facets; ++i) {
    vb[i] = static_cast<float>(corners[i]);
    extent = std::max(extent, std::abs(corners[i]));
  }
  for (std::size_t f = 0; f < n_facets; ++f)
    for (int c = 0; c < 3; ++c) ib[3 * f + c] = static_cast<unsigned>(3 * f + c);
  rtcCommitGeometry(geom);
  rtcAttachGeometry(dev.scene, geom);
  rtcReleaseGeometry(geom);
  rtcSetSceneBuildQuality(dev.scene, RTC_BUILD_QUALITY_HIGH);
  rtcCommitScene(dev.scene);
  // Rays start this far off the surface (float vertices: well above their rounding).
  const float offset = static_cast<float>(std::max(extent, 1e-3) * 1e-5);
  const std::size_t n_dir = grid.size();
  std::vector<Eigen::Vector3f> dirs(n_dir);
  for (std::size_t k = 0; k < n_dir; ++k) dirs[k] = grid.direction(k).cast<float>();
  std::vector<std::uint8_t> masks(n_facets * n_dir, 0);
  parallel_for(
      n_facets, threads,
      [&](std::size_t begin, std::size_t end) {
        RTCIntersectContext context;
        rtcInitIntersectContext(&context);
        for (std::size_t f = begin; f < end; ++f) {
          const Eigen::Vector3d nrm(normals[3 * f], normals[3 * f + 1], normals[3 * f + 2]);
          const Eigen::Map<const Eigen::Vector3d> a(corners + 9 * f), b(corners + 9 * f + 3),
              c(corners + 9 * f + 6);
          std::array<Eigen::Vector3f, kVisibilitySamples> points;
          for (int s = 0; s < kVisibilitySamples; ++s)
            points[s] =
                (kSamples[s][0] * a + kSamples[s][1] * b + kSamples[s][2] * c).cast<float>() +
                offset * nrm.cast<float>();
          const Eigen::Vector3f nf = nrm.cast<float>();
          for (std::size_t k = 0; k < n_dir; ++k) {
            // Behind the facet the kernel's own cosine test removes it: the mask
            // records occlusion by the rest of the mesh only.
            if (!(nf.dot(dirs[k]) > 0.0f)) {
              masks[k * n_facets + f] = 0xFF;
              continue;
            }
            std::uint8_t bits = 0;
            for (int s = 0; s < kVisibilitySamples; ++s) {
              RTCRay ray;
              ray.org_x = points[s].x();
              ray.org_y = points[s].y();
              ray.org_z = points[s].z();
              ray.dir_x = dirs[k].x();
              ray.dir_y = dirs[k].y();
              ray.dir_z = dirs[k].z();
              ray.tnear = 0.0f;
              ray.tfar = std::numeric_limits<float>::infinity();
              ray.time = 0.0f;
              ray.mask = 0xFFFFFFFFu;
              ray.id = 0;
              ray.flags = 0;
              rtcOccluded1(dev.scene, &context, &ray);
              // Embree sets tfar to -inf on a hit.
              if (ray.tfar >= 0.0f) bits = static_cast<std::uint8_t>(bits | (1u << s));
            }
            masks[k * n_facets + f] = bits;
          }
        }
      },
      1);
  return masks;
}

Visibility::Visibility(const std::uint8_t* masks, std::size_t n_facets, int grid_n)
    : masks_(masks), n_facets_(n_facets), grid_(grid_n) {
  require(masks != nullptr || n_facets == 0, "visibility masks are missing");
}

double Visibility::lit_and_seen(std::size_t f, const Cells& sun, const Cells& obs) const {
  // Cell-major masks: the same facet in the rows of the eight cells.
  std::uint8_t ms[4], mo[4];
  std::uint8_t all = 0xFF;
  for (int i = 0; i < 4; ++i) {
    ms[i] = masks_[sun.cell[i] * n_facets_ + f];
    mo[i] = masks_[obs.cell[i] * n_facets_ + f];
    all = static_cast<std::uint8_t>(all & ms[i] & mo[i]);
  }
  // Nothing in the way at any of the cells: exactly 1 (a convex mesh is unchanged).
  if (all == 0xFF) return 1.0;
  double sum = 0.0;
  for (int i = 0; i < 4; ++i) {
    if (!ms[i] || sun.weight[i] == 0.0) continue;
    double part = 0.0;
    for (int j = 0; j < 4; ++j)
      part += obs.weight[j] * __builtin_popcount(static_cast<unsigned>(ms[i] & mo[j]));
    sum += sun.weight[i] * part;
  }
  return sum / kVisibilitySamples;
}

double Visibility::seen(std::size_t f, const Cells& obs) const {
  std::uint8_t mo[4];
  for (int j = 0; j < 4; ++j) mo[j] = masks_[obs.cell[j] * n_facets_ + f];
  if ((mo[0] & mo[1] & mo[2] & mo[3]) == 0xFF) return 1.0;
  double sum = 0.0;
  for (int j = 0; j < 4; ++j)
    sum += obs.weight[j] * __builtin_popcount(static_cast<unsigned>(mo[j]));
  return sum / kVisibilitySamples;
}

}  // namespace rsolc
