#include "bindings.hpp"

#include <map>

#include "rsolc/mesh.hpp"

namespace rsolc_py {

void bind_mesh(py::module_& m) {
  m.def(
      "load_mesh",
      [](const std::string& path, const std::vector<std::string>& material_names, double scale,
         const std::string& default_material, const std::map<std::string, std::string>& aliases) {
        rsolc::Mesh mesh;
        {
          py::gil_scoped_release release;
          mesh = rsolc::load_mesh(path, material_names, scale, default_material, aliases);
        }
        const auto f = static_cast<py::ssize_t>(mesh.n_facets());
        auto normals = empty<double>({f, 3});
        auto centroids = empty<double>({f, 3});
        auto areas = empty<double>({f});
        auto material = empty<std::int32_t>({f});
        auto corners = empty<double>({f, 3, 3});
        std::copy(mesh.corners.begin(), mesh.corners.end(), corners.mutable_data());
        std::copy(mesh.normals.begin(), mesh.normals.end(), normals.mutable_data());
        std::copy(mesh.centroids.begin(), mesh.centroids.end(), centroids.mutable_data());
        std::copy(mesh.areas.begin(), mesh.areas.end(), areas.mutable_data());
        std::copy(mesh.material.begin(), mesh.material.end(), material.mutable_data());
        py::dict out;
        out["normals"] = normals;
        out["areas"] = areas;
        out["centroids"] = centroids;
        out["material_index"] = material;
        out["corners"] = corners;
        out["dropped_faces"] = mesh.dropped_faces;
        return out;
      },
      py::arg("path"), py::arg("material_names"), py::arg("scale") = 1.0,
      py::arg("default_material") = "", py::arg("aliases") = std::map<std::string, std::string>{});
}

}  // namespace rsolc_py
