// The light-curve kernel (paper Eq. 9, 12–14; docs/physics.md §2): for each
// sample, the reflected intensity sum_j A_j rho_j cos(theta_i) cos(theta_r),
// the visible-and-illuminated area per material and the projected area.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "rsolc/brdf.hpp"

namespace rsolc {

class Visibility;

// Facets regrouped by material in structure-of-arrays form, so that the
// inner loop runs over facets sharing one set of BRDF parameters. With
// merge_parallel, facets of one material with the same normal (bit for
// bit) are merged into one of the summed area: exact for this kernel, which sees
// a facet only through its normal, area and material (a module that needs
// facet positions, like self-shadowing, builds the table unmerged).
class FacetTable {
 public:
  // normals: F x 3 unit vectors; areas: F (m^2); material: F indices in
  // [0, n_materials).
  FacetTable(const double* normals, const double* areas, const int* material, std::size_t n_facets,
             std::size_t n_materials, bool merge_parallel = true);

  std::size_t n_facets() const { return area_.size(); }  // after merging
  std::size_t n_input_facets() const { return n_input_; }
  std::size_t n_materials() const { return group_begin_.size() - 1; }
  std::size_t group_begin(std::size_t m) const { return group_begin_[m]; }
  std::size_t group_end(std::size_t m) const { return group_begin_[m + 1]; }
  const double* nx() const { return nx_.data(); }
  const double* ny() const { return ny_.data(); }
  const double* nz() const { return nz_.data(); }
  const double* area() const { return area_.data(); }
  // The input facet of each slot (its first, where parallel facets merged).
  const std::uint32_t* input_index() const { return input_.data(); }

 private:
  std::vector<double> nx_, ny_, nz_, area_;
  std::vector<std::uint32_t> input_;
  std::vector<std::size_t> group_begin_;
  std::size_t n_input_ = 0;
};

// A batch of n_sets independent evaluations sharing one mesh. Each set has
// n_samples samples. Strides (in doubles) select per-set data; a stride of 0
// shares one array across the batch (for example one geometry, many
// material parameter sets during a fit).
struct KernelBatch {
  const double* materials = nullptr;  // n_materials x 8 per set
  std::size_t materials_stride = 0;
  const double* sun = nullptr;  // n_samples x 3 per set, mesh frame, unit
  const double* observer = nullptr;
  std::size_t geometry_stride = 0;
  std::size_t n_sets = 1;
  std::size_t n_samples = 0;
  // Self-shadowing (rsolc/visibility.hpp): each facet's area is weighted by
  // its share lit and seen; needs a FacetTable built unmerged.
  const Visibility* visibility = nullptr;
};

struct KernelOutput {
  double* intensity = nullptr;       // n_sets x n_samples (m^2 sr^-1)
  double* material_area = nullptr;   // n_sets x n_samples x M, or null
  double* projected_area = nullptr;  // n_sets x n_samples, or null
};

void reflected_intensity(const FacetTable& facets, const KernelBatch& batch,
                         const KernelOutput& out, int threads);

// Eq. 10: -26.74 - 2.5 log10(I / R^2); +inf when I <= 0.
double apparent_magnitude(double intensity_m2_sr, double range_m);

}  // namespace rsolc
