#include "rsolc/lightcurve.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>

#include "rsolc/parallel.hpp"
#include "rsolc/radiometry.hpp"
#include "rsolc/visibility.hpp"

namespace rsolc {

FacetTable::FacetTable(const double* normals, const double* areas, const int* material,
                       std::size_t n_facets, std::size_t n_materials, bool merge_parallel)
    : n_input_(n_facets) {
  require(n_materials > 0, "a mesh needs at least one material");
  for (std::size_t j = 0; j < n_facets; ++j)
    require(material[j] >= 0 && static_cast<std::size_t>(material[j]) < n_materials,
            "facet " + std::to_string(j) + " has material index " + std::to_string(material[j]) +
                ", expected 0.." + std::to_string(n_materials - 1));
  // Facets of one material with the same normal (bit for bit) reflect
  // alike (the kernel sees a facet only through its normal, area and
  // material), so they become one facet with the summed area: a flat panel
  // cut into many triangles costs one. Only exact equality merges, so the
  // result is the unmerged sum up to the rounding of the area sums (a
  // tolerance would move facets across the horizon, where Eq. 7's
  // first-surface term jumps). Areas add in file order: deterministic.
  using Key = std::array<std::uint64_t, 4>;
  auto bits = [](double x) {
    std::uint64_t u;
    std::memcpy(&u, &x, sizeof u);
    return x == 0.0 ? std::uint64_t{0} : u;  // +0 and -0 alike
  };
  std::map<Key, std::size_t> seen;
  std::vector<std::vector<std::size_t>> by_material(n_materials);
  std::vector<double> nx, ny, nz, ar;
  std::vector<int> mat;
  std::vector<std::uint32_t> first_input;
  for (std::size_t j = 0; j < n_facets; ++j) {
    const double* n = normals + 3 * j;
    std::size_t slot = nx.size();
    if (merge_parallel) {
      const Key key{bits(n[0]), bits(n[1]), bits(n[2]), static_cast<std::uint64_t>(material[j])};
      const auto [it, inserted] = seen.emplace(key, slot);
      if (!inserted) {
        ar[it->second] += areas[j];
        continue;
      }
    }
    nx.push_back(n[0]);
    ny.push_back(n[1]);
    nz.push_back(n[2]);
    ar.push_back(areas[j]);
    first_input.push_back(static_cast<std::uint32_t>(j));
    mat.push_back(material[j]);
    by_material[static_cast<std::size_t>(material[j])].push_back(slot);
  }
  group_begin_.assign(n_materials + 1, 0);
  for (std::size_t m = 0; m < n_materials; ++m) {
    group_begin_[m + 1] = group_begin_[m] + by_material[m].size();
    for (std::size_t slot : by_material[m]) {
      nx_.push_back(nx[slot]);
      ny_.push_back(ny[slot]);
      nz_.push_back(nz[slot]);
      area_.push_back(ar[slot]);
      input_.push_back(first_input[slot]);
    }
  }
}

namespace {

// asin(x) for 0 <= x <= 0.7072, branch-free so the loop vectorises: the
// rational approximation of fdlibm's e_asin.c on [0, 0.5), and
// asin(x) = pi/2 - 2 asin(sqrt((1 - x)/2)) above (error < 5e-16 relative).
inline double asin_half_range(double x) {
  constexpr double pS0 = 1.66666666666666657415e-01, pS1 = -3.25565818622400915405e-01,
                   pS2 = 2.01212532134862925881e-01, pS3 = -4.00555345006794114027e-02,
                   pS4 = 7.91534994289814532176e-04, pS5 = 3.47933107596021167570e-05,
                   qS1 = -2.40339491173441421878e+00, qS2 = 2.02094576023350569471e+00,
                   qS3 = -6.88283971605453293030e-01, qS4 = 7.70381505559019352791e-02;
  constexpr double half_pi = 1.57079632679489661923;
  // Both branches are evaluated and one is selected, so the loop has no
  // control flow and vectorises.
  const bool small = x < 0.5;
  const double t_hi = 0.5 * (1.0 - x);
  const double s_hi = std::sqrt(t_hi);
  const double t = small ? x * x : t_hi;
  const double s = small ? x : s_hi;
  const double p = t * (pS0 + t * (pS1 + t * (pS2 + t * (pS3 + t * (pS4 + t * pS5)))));
  const double q = 1.0 + t * (qS1 + t * (qS2 + t * (qS3 + t * qS4)));
  const double a = s + s * (p / q);
  const double a_hi = half_pi - 2.0 * a;
  return small ? a : a_hi;
}

// Samples handled together, so that the vector loop over the facets they
// keep is long enough to run at full width.
constexpr std::size_t kBlock = 16;

// Per-thread scratch: the kept (facet, sample) pairs of one block, and
// the cosines of one sample against every facet of one material.
struct Scratch {
  std::vector<double> ci, cr, q, area, spec_scale, shadow_exp, term, lit;
  std::vector<double> all_ci, all_cr;
  std::vector<std::uint32_t> index;
  Scratch(std::size_t pairs, std::size_t facets)
      : ci(pairs),
        cr(pairs),
        q(pairs),
        area(pairs),
        spec_scale(pairs),
        shadow_exp(pairs),
        term(pairs),
        lit(pairs),
        all_ci(facets),
        all_cr(facets),
        index(facets + 1) {}
};

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define RSOLC_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define RSOLC_CLONES
#endif

// The cosines of one sample against facets [begin, end), and the projected
// area (four interleaved partial sums in a fixed order: fast, and the same
// on every machine).
RSOLC_CLONES
double facet_cosines(const FacetTable& f, std::size_t begin, std::size_t end, const Vec3& s,
                     const Vec3& o, double* all_ci, double* all_cr) {
  const double* nx = f.nx() + begin;
  const double* ny = f.ny() + begin;
  const double* nz = f.nz() + begin;
  const double* area = f.area() + begin;
  const std::size_t n = end - begin;
  const double sx = s.x(), sy = s.y(), sz = s.z();
  const double ox = o.x(), oy = o.y(), oz = o.z();
#pragma omp simd
  for (std::size_t j = 0; j < n; ++j) {
    all_cr[j] = nx[j] * ox + ny[j] * oy + nz[j] * oz;
    all_ci[j] = nx[j] * sx + ny[j] * sy + nz[j] * sz;
  }
  double part[4] = {0.0, 0.0, 0.0, 0.0};
  std::size_t j = 0;
  for (; j + 4 <= n; j += 4)
    for (std::size_t l = 0; l < 4; ++l) part[l] += area[j + l] * std::max(all_cr[j + l], 0.0);
  for (; j < n; ++j) part[0] += area[j] * std::max(all_cr[j], 0.0);
  return (part[0] + part[1]) + (part[2] + part[3]);
}

// The expensive Beard–Maxwell terms of the kept pairs, in one vector loop.
// Elementwise IEEE operations only (no FMA contraction under -std=c++17, no
// reduction), so every clone gives the same bits.
RSOLC_CLONES
void kept_terms(std::size_t kept, const BeardMaxwell& m, Scratch& w) {
  const double sigma2 = m.sigma * m.sigma;
  const double two_inv_omega = 2.0 / m.omega;
  const double rho_d = m.rho_d, rho_v = m.rho_v;
  const double* ci = w.ci.data();
  const double* cr = w.cr.data();
  const double* qv = w.q.data();
  const double* av = w.area.data();
  const double* scale = w.spec_scale.data();
  const double* shadow_exp = w.shadow_exp.data();
  double* term = w.term.data();
  double* lit = w.lit.data();
#pragma omp simd
  for (std::size_t k = 0; k < kept; ++k) {
    const double q = qv[k];
    const double cos_n = 1.0 - 0.5 * q;
    const double sin2_n = q - 0.25 * q * q;
    const double ratio = asin_half_range(0.5 * std::sqrt(q)) * two_inv_omega;  // theta_n/Omega
    const double denom = (sigma2 * cos_n * cos_n + sin2_n) * (1.0 + ratio);
    const double spec = scale[k] * cos_n * (1.0 + ratio * shadow_exp[k]);
    const double sum_c = ci[k] + cr[k];
    const double cc = ci[k] * cr[k];
    // A [spec/denom + (rho_d + rho_v/sum_c) cc] over one division.
    term[k] = av[k] * (spec * sum_c + (rho_d * sum_c + rho_v) * cc * denom) / (denom * sum_c);
    lit[k] = av[k] * cc;
  }
}

// One block of samples [t0, t0 + nb) of one parameter set. For each
// material, a cheap branch-free pass over every facet keeps the (facet,
// sample) pairs that face both the Sun and the observer (about a quarter on
// random geometry); the expensive Beard–Maxwell terms then run on the kept
// pairs of the whole block in one vector loop. Sums run in facet order per
// sample, so results do not depend on vector width or thread count.
void sample_block(const FacetTable& f, const std::vector<BeardMaxwell>& mats, const Vec3* sun,
                  const Vec3* obs, std::size_t nb, double* intensity, double* material_area,
                  double* projected, Scratch& w, const Visibility* vis) {
  const std::size_t n_mat = f.n_materials();
  const double* nx = f.nx();
  const double* ny = f.ny();
  const double* nz = f.nz();
  const double* area = f.area();
  PairGeometry geo[kBlock];
  Visibility::Cells sun_cells[kBlock], obs_cells[kBlock];
  const std::uint32_t* input = f.input_index();
  for (std::size_t b = 0; b < nb; ++b) {
    geo[b] = pair_geometry(sun[b], obs[b]);
    intensity[b] = 0.0;
    projected[b] = 0.0;
    if (vis) {
      sun_cells[b] = vis->locate(sun[b]);
      obs_cells[b] = vis->locate(obs[b]);
    }
  }
  for (std::size_t mi = 0; mi < n_mat; ++mi) {
    const std::size_t begin = f.group_begin(mi), end = f.group_end(mi);
    std::size_t kept = 0;
    std::size_t first[kBlock + 1];
    for (std::size_t b = 0; b < nb; ++b) {
      first[b] = kept;
      const PairGeometry& g = geo[b];
      const MaterialTerms mt = material_terms(mats[mi], g);
      const double scale = 0.25 * mt.fresnel * mats[mi].B;
      const double proj =
          facet_cosines(f, begin, end, sun[b], obs[b], w.all_ci.data(), w.all_cr.data());
      if (vis) {
        // The projected area counts only what the observer sees.
        double seen = 0.0;
        for (std::size_t j = 0; j < end - begin; ++j)
          if (w.all_cr[j] > 0.0)
            seen += area[begin + j] * w.all_cr[j] * vis->seen(input[begin + j], obs_cells[b]);
        projected[b] += seen;
      } else {
        projected[b] += proj;
      }
      if (!g.valid) continue;  // s = -o: no facet faces both
      // Indices of the facets facing both directions, without a branch.
      std::size_t n_kept = 0;
      const std::size_t n = end - begin;
      for (std::size_t j = 0; j < n; ++j) {
        w.index[n_kept] = static_cast<std::uint32_t>(j);
        n_kept += static_cast<std::size_t>((w.all_ci[j] > 0.0) & (w.all_cr[j] > 0.0));
      }
      const double hx = g.half.x(), hy = g.half.y(), hz = g.half.z();
      for (std::size_t i = 0; i < n_kept; ++i) {
        const std::size_t j = w.index[i];
        const double dx = nx[begin + j] - hx, dy = ny[begin + j] - hy, dz = nz[begin + j] - hz;
        w.ci[kept + i] = w.all_ci[j];
        w.cr[kept + i] = w.all_cr[j];
        w.q[kept + i] = dx * dx + dy * dy + dz * dz;
        w.area[kept + i] =
            vis ? area[begin + j] * vis->lit_and_seen(input[begin + j], sun_cells[b], obs_cells[b])
                : area[begin + j];
        w.spec_scale[kept + i] = scale;
        w.shadow_exp[kept + i] = mt.shadow_exp;
      }
      kept += n_kept;
    }
    first[nb] = kept;
    kept_terms(kept, mats[mi], w);
    for (std::size_t b = 0; b < nb; ++b) {
      double sum = 0.0, lit = 0.0;
      for (std::size_t k = first[b]; k < first[b + 1]; ++k) {
        sum += w.term[k];
        lit += w.lit[k];
      }
      intensity[b] += sum;
      if (material_area) material_area[b * n_mat + mi] = lit;
    }
  }
}

}  // namespace

void reflected_intensity(const FacetTable& facets, const KernelBatch& batch,
                         const KernelOutput& out, int threads) {
  const std::size_t n_mat = facets.n_materials();
  std::size_t widest = 1;
  for (std::size_t mi = 0; mi < n_mat; ++mi)
    widest = std::max(widest, facets.group_end(mi) - facets.group_begin(mi));
  // Work items are blocks of samples that never straddle two sets.
  const std::size_t blocks_per_set = (batch.n_samples + kBlock - 1) / kBlock;
  parallel_for(
      batch.n_sets * blocks_per_set, threads,
      [&](std::size_t begin, std::size_t end) {
        Scratch scratch(kBlock * widest + 1, widest);
        std::vector<BeardMaxwell> mats(n_mat);
        std::size_t loaded_set = std::numeric_limits<std::size_t>::max();
        Vec3 sun[kBlock], obs[kBlock];
        double projected[kBlock];
        for (std::size_t item = begin; item < end; ++item) {
          const std::size_t set = item / blocks_per_set;
          const std::size_t t0 = (item % blocks_per_set) * kBlock;
          const std::size_t nb = std::min(kBlock, batch.n_samples - t0);
          if (set != loaded_set) {
            const double* mp = batch.materials + set * batch.materials_stride;
            for (std::size_t mi = 0; mi < n_mat; ++mi)
              mats[mi] = BeardMaxwell::from_array(mp + 8 * mi);
            loaded_set = set;
          }
          const double* sp = batch.sun + set * batch.geometry_stride + 3 * t0;
          const double* op = batch.observer + set * batch.geometry_stride + 3 * t0;
          for (std::size_t b = 0; b < nb; ++b) {
            sun[b] = Vec3(sp[3 * b], sp[3 * b + 1], sp[3 * b + 2]);
            obs[b] = Vec3(op[3 * b], op[3 * b + 1], op[3 * b + 2]);
          }
          const std::size_t idx = set * batch.n_samples + t0;
          sample_block(facets, mats, sun, obs, nb, out.intensity + idx,
                       out.material_area ? out.material_area + idx * n_mat : nullptr, projected,
                       scratch, batch.visibility);
          if (out.projected_area) std::copy(projected, projected + nb, out.projected_area + idx);
        }
      },
      1);
}

double apparent_magnitude(double intensity_m2_sr, double range_m) {
  if (!(intensity_m2_sr > 0.0)) return std::numeric_limits<double>::infinity();
  return constants::sun_magnitude - 2.5 * std::log10(intensity_m2_sr / (range_m * range_m));
}

}  // namespace rsolc
