// Mesh loading through assimp: triangulated facets with outward normals,
// areas, centroids and a material index into the caller's material table.
#pragma once

#include <cstddef>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace rsolc {

struct Mesh {
  std::vector<double> normals;    // F x 3, unit, outward
  std::vector<double> areas;      // F, m^2
  std::vector<double> centroids;  // F x 3, m
  std::vector<int> material;      // F, index into the material table
  std::vector<double> corners;    // F x 9: the triangle's three vertices, m (ray casting)
  std::size_t dropped_faces = 0;  // zero-area faces removed
  std::size_t n_facets() const { return areas.size(); }
};

// Raised when the mesh cannot be read or does not match the material table.
class MeshError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Loads any format assimp reads. Each face's material name, after the
// aliases (mesh name -> table name) are applied, must be one of
// material_names; faces with assimp's implicit "DefaultMaterial" or no name
// (formats without materials, like STL) take default_material when it is
// non-empty. scale converts file units to metres.
Mesh load_mesh(const std::string& path, const std::vector<std::string>& material_names,
               double scale = 1.0, const std::string& default_material = "",
               const std::map<std::string, std::string>& aliases = {});

}  // namespace rsolc
