#include "bindings.hpp"

#include <optional>

#include "rsolc/lightcurve.hpp"
#include "rsolc/visibility.hpp"

namespace rsolc_py {

void bind_lightcurve(py::module_& m) {
  m.def(
      "reflected_intensity",
      [](const py::object& normals, const py::object& areas, const py::object& material_index,
         const py::object& materials, const py::object& sun, const py::object& observer,
         int threads, bool merge_parallel, const py::object& visibility, int grid_n) {
        auto nr = array_arg<double>(normals, "normals", {-1, 3}, "(F, 3)");
        const py::ssize_t f = nr.shape(0);
        auto ar = array_arg<double>(areas, "areas", {f}, "(F,) like normals");
        auto mi =
            array_arg<std::int32_t>(material_index, "material_index", {f}, "(F,) like normals");
        const bool batched_mat = ndim_of(materials, "materials") == 3;
        auto mt =
            batched_mat
                ? array_arg<double>(materials, "materials", {-1, -1, 8}, "(M, 8) or (P, M, 8)")
                : array_arg<double>(materials, "materials", {-1, 8}, "(M, 8) or (P, M, 8)");
        const py::ssize_t n_mat = mt.shape(batched_mat ? 1 : 0);
        const bool batched_geo = ndim_of(sun, "sun") == 3;
        auto s = batched_geo ? array_arg<double>(sun, "sun", {-1, -1, 3}, "(N, 3) or (P, N, 3)")
                             : array_arg<double>(sun, "sun", {-1, 3}, "(N, 3) or (P, N, 3)");
        const py::ssize_t n = s.shape(batched_geo ? 1 : 0);
        auto o = batched_geo
                     ? array_arg<double>(observer, "observer", {s.shape(0), n, 3}, "like sun")
                     : array_arg<double>(observer, "observer", {n, 3}, "like sun");
        py::ssize_t sets = 1;
        if (batched_mat) sets = mt.shape(0);
        if (batched_geo) {
          require_dim(!batched_mat || s.shape(0) == sets,
                      "materials (P, M, 8) and sun (P, N, 3) must agree on P: got " +
                          std::to_string(sets) + " and " + std::to_string(s.shape(0)));
          sets = s.shape(0);
        }
        const bool batched = batched_mat || batched_geo;
        rsolc::KernelBatch batch;
        batch.materials = mt.data();
        batch.materials_stride = batched_mat ? static_cast<std::size_t>(n_mat * 8) : 0;
        batch.sun = s.data();
        batch.observer = o.data();
        batch.geometry_stride = batched_geo ? static_cast<std::size_t>(n * 3) : 0;
        batch.n_sets = static_cast<std::size_t>(sets);
        batch.n_samples = static_cast<std::size_t>(n);
        std::vector<py::ssize_t> shape =
            batched ? std::vector<py::ssize_t>{sets, n} : std::vector<py::ssize_t>{n};
        std::vector<py::ssize_t> area_shape = shape;
        area_shape.push_back(n_mat);
        auto intensity = empty<double>(shape);
        auto projected = empty<double>(shape);
        auto material_area = empty<double>(area_shape);
        rsolc::KernelOutput out{intensity.mutable_data(), material_area.mutable_data(),
                                projected.mutable_data()};
        const double* np_ = nr.data();
        const double* ap = ar.data();
        const std::int32_t* mp = mi.data();
        std::optional<py::array_t<std::uint8_t, py::array::c_style>> masks;
        if (!visibility.is_none()) {
          const rsolc::DirectionGrid grid(grid_n);
          masks = array_arg<std::uint8_t>(visibility, "visibility",
                                          {static_cast<py::ssize_t>(grid.size()), f},
                                          "(6 grid_n^2, F) uint8");
        }
        {
          py::gil_scoped_release release;
          std::optional<rsolc::Visibility> vis;
          if (masks) {
            vis.emplace(masks->data(), static_cast<std::size_t>(f), grid_n);
            batch.visibility = &*vis;
          }
          // Masks belong to input facets: no merging under self-shadowing.
          const rsolc::FacetTable table(np_, ap, mp, static_cast<std::size_t>(f),
                                        static_cast<std::size_t>(n_mat), merge_parallel && !masks);
          rsolc::reflected_intensity(table, batch, out, threads);
        }
        return py::make_tuple(intensity, material_area, projected);
      },
      py::arg("normals"), py::arg("areas"), py::arg("material_index"), py::arg("materials"),
      py::arg("sun"), py::arg("observer"), py::arg("threads") = 0, py::arg("merge_parallel") = true,
      py::arg("visibility") = py::none(), py::arg("grid_n") = 0);

  m.def(
      "apparent_magnitude",
      [](const py::object& intensity, const py::object& range_m) {
        auto in = array_arg<double>(intensity, "intensity", {-1}, "(N,)");
        auto r = array_arg<double>(range_m, "range_m", {in.shape(0)}, "(N,) like intensity");
        auto out = empty<double>({in.shape(0)});
        double* o = out.mutable_data();
        for (py::ssize_t i = 0; i < in.shape(0); ++i)
          o[i] = rsolc::apparent_magnitude(in.data()[i], r.data()[i]);
        return out;
      },
      py::arg("intensity"), py::arg("range_m"));
}

}  // namespace rsolc_py
