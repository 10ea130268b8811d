#include "rsolc/lightcurve.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "rsolc/parallel.hpp"
#include "rsolc/radiometry.hpp"

namespace rsolc {

FacetTable::FacetTable(const double* normals, const double* areas, const int* material,
                       std::size_t n_facets, std::size_t n_materials) {
  require(n_materials > 0, "a mesh needs at least one material");
  std::vector<std::size_t> order(n_facets);
  std::iota(order.begin(), order.end(), std::size_t{0});
  for (std::size_t j = 0; j < n_facets; ++j)
    require(material[j] >= 0 && static_cast<std::size_t>(material[j]) < n_materials,
            "facet " + std::to_string(j) + " has material index " + std::to_string(material[j]) +
                ", expected 0.." + std::to_string(n_materials - 1));
  // Stable, so facets keep their file order within a material and sums are
  // reproducible.
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return material[a] < material[b]; });
  nx_.resize(n_facets);
  ny_.resize(n_facets);
  nz_.resize(n_facets);
  area_.resize(n_facets);
  group_begin_.assign(n_materials + 1, 0);
  for (std::size_t i = 0; i < n_facets; ++i) {
    const std::size_t j = order[i];
    nx_[i] = normals[3 * j];
    ny_[i] = normals[3 * j + 1];
    nz_[i] = normals[3 * j + 2];
    area_[i] = areas[j];
    group_begin_[static_cast<std::size_t>(material[j]) + 1] += 1;
  }
  std::partial_sum(group_begin_.begin(), group_begin_.end(), group_begin_.begin());
}

namespace {

// One sample against all facets of one material. Returns the intensity and
// adds the material's Eq. 9 area and the projected area.
struct GroupSums {
  double intensity = 0.0;
  double area = 0.0;
  double projected = 0.0;
};

GroupSums sample_group(const FacetTable& f, std::size_t begin, std::size_t end,
                       const BeardMaxwell& m, const Vec3& s, const Vec3& o) {
  GroupSums sums;
  const double* nx = f.nx();
  const double* ny = f.ny();
  const double* nz = f.nz();
  const double* area = f.area();
  const PairTerms pt = pair_terms(m, s, o);
  const double hx = pt.half.x(), hy = pt.half.y(), hz = pt.half.z();
  const double sigma2 = m.sigma * m.sigma;
  const double spec_scale = 0.25 * pt.fresnel * m.B;
  const double inv_omega = 1.0 / m.omega;
  for (std::size_t j = begin; j < end; ++j) {
    const double cr = nx[j] * o.x() + ny[j] * o.y() + nz[j] * o.z();
    if (!(cr > 0.0)) continue;
    sums.projected += area[j] * cr;
    const double ci = nx[j] * s.x() + ny[j] * s.y() + nz[j] * s.z();
    if (!(ci > 0.0) || !pt.valid) continue;
    const double dx = nx[j] - hx, dy = ny[j] - hy, dz = nz[j] - hz;
    const double q = dx * dx + dy * dy + dz * dz;
    const double cos_n = 1.0 - 0.5 * q;
    const double sin2_n = q - 0.25 * q * q;
    const double ratio = 2.0 * std::asin(0.5 * std::sqrt(q)) * inv_omega;
    const double shadow = (1.0 + ratio * pt.shadow_exp) / (1.0 + ratio);
    const double cc = ci * cr;
    const double specular = spec_scale * shadow * cos_n / (sigma2 * cos_n * cos_n + sin2_n);
    sums.intensity += area[j] * (specular + (m.rho_d + m.rho_v / (ci + cr)) * cc);
    sums.area += area[j] * cc;
  }
  return sums;
}

}  // namespace

void reflected_intensity(const FacetTable& facets, const KernelBatch& batch,
                         const KernelOutput& out, int threads) {
  const std::size_t n_mat = facets.n_materials();
  const std::size_t total = batch.n_sets * batch.n_samples;
  parallel_for(
      total, threads,
      [&](std::size_t begin, std::size_t end) {
        std::vector<BeardMaxwell> mats(n_mat);
        std::size_t loaded_set = std::numeric_limits<std::size_t>::max();
        for (std::size_t idx = begin; idx < end; ++idx) {
          const std::size_t set = idx / batch.n_samples;
          const std::size_t t = idx % batch.n_samples;
          if (set != loaded_set) {
            const double* mp = batch.materials + set * batch.materials_stride;
            for (std::size_t mi = 0; mi < n_mat; ++mi)
              mats[mi] = BeardMaxwell::from_array(mp + 8 * mi);
            loaded_set = set;
          }
          const double* sp = batch.sun + set * batch.geometry_stride + 3 * t;
          const double* op = batch.observer + set * batch.geometry_stride + 3 * t;
          const Vec3 s(sp[0], sp[1], sp[2]);
          const Vec3 o(op[0], op[1], op[2]);
          double intensity = 0.0, projected = 0.0;
          for (std::size_t mi = 0; mi < n_mat; ++mi) {
            const GroupSums g =
                sample_group(facets, facets.group_begin(mi), facets.group_end(mi), mats[mi], s, o);
            intensity += g.intensity;
            projected += g.projected;
            if (out.material_area) out.material_area[idx * n_mat + mi] = g.area;
          }
          out.intensity[idx] = intensity;
          if (out.projected_area) out.projected_area[idx] = projected;
        }
      },
      16);
}

double apparent_magnitude(double intensity_m2_sr, double range_m) {
  if (!(intensity_m2_sr > 0.0)) return std::numeric_limits<double>::infinity();
  return constants::sun_magnitude - 2.5 * std::log10(intensity_m2_sr / (range_m * range_m));
}

}  // namespace rsolc
