#include "bindings.hpp"

#include "rsolc/visibility.hpp"

namespace rsolc_py {

void bind_visibility(py::module_& m) {
  m.def(
      "visibility_masks",
      [](const py::object& corners, const py::object& normals, int grid_n, int threads) {
        auto c = array_arg<double>(corners, "corners", {-1, 3, 3}, "(F, 3, 3)");
        const py::ssize_t f = c.shape(0);
        auto n = array_arg<double>(normals, "normals", {f, 3}, "(F, 3) like corners");
        const rsolc::DirectionGrid grid(grid_n);
        const auto d = static_cast<py::ssize_t>(grid.size());
        std::vector<std::uint8_t> masks;
        {
          py::gil_scoped_release release;
          masks = rsolc::visibility_masks(c.data(), n.data(), static_cast<std::size_t>(f), grid,
                                          threads);
        }
        auto out = empty<std::uint8_t>({d, f});
        std::copy(masks.begin(), masks.end(), out.mutable_data());
        return out;
      },
      py::arg("corners"), py::arg("normals"), py::arg("grid_n"), py::arg("threads") = 0);
  m.def(
      "grid_directions",
      [](int grid_n) {
        const rsolc::DirectionGrid grid(grid_n);
        const auto d = static_cast<py::ssize_t>(grid.size());
        auto out = empty<double>({d, 3});
        double* o = out.mutable_data();
        for (py::ssize_t k = 0; k < d; ++k) {
          const Eigen::Vector3d v = grid.direction(static_cast<std::size_t>(k));
          for (int c = 0; c < 3; ++c) o[3 * k + c] = v[c];
        }
        return out;
      },
      py::arg("grid_n"));
}

}  // namespace rsolc_py
