#include "rsolc/mesh.hpp"

#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <Eigen/Geometry>
#include <assimp/Importer.hpp>
#include <cmath>
#include <functional>

#include "rsolc/types.hpp"

namespace rsolc {

namespace {

std::string join(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) out += (i ? ", " : "") + names[i];
  return out;
}

// Applies node transforms so that meshes placed by a scene graph (glTF)
// land where the file puts them.
void collect(const aiScene* scene, const aiNode* node, const aiMatrix4x4& parent,
             const std::function<void(const aiMesh*, const aiMatrix4x4&)>& visit) {
  const aiMatrix4x4 here = parent * node->mTransformation;
  for (unsigned i = 0; i < node->mNumMeshes; ++i) visit(scene->mMeshes[node->mMeshes[i]], here);
  for (unsigned i = 0; i < node->mNumChildren; ++i) collect(scene, node->mChildren[i], here, visit);
}

}  // namespace

Mesh load_mesh(const std::string& path, const std::vector<std::string>& material_names,
               double scale, const std::string& default_material,
               const std::map<std::string, std::string>& aliases) {
  require(scale > 0.0 && std::isfinite(scale), "mesh scale must be > 0");
  Assimp::Importer importer;
  // No aiProcess_FindDegenerates: rsolc drops and counts zero-area faces
  // itself. No vertex joining: normals come from each face's winding.
  const aiScene* scene = importer.ReadFile(path, aiProcess_Triangulate | aiProcess_SortByPType);
  if (!scene || !scene->mRootNode || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE))
    throw MeshError(path + ": cannot read mesh: " + importer.GetErrorString());

  std::vector<int> table_index(scene->mNumMaterials, -1);
  for (unsigned i = 0; i < scene->mNumMaterials; ++i) {
    aiString name;
    scene->mMaterials[i]->Get(AI_MATKEY_NAME, name);
    std::string mat = name.C_Str();
    if (const auto alias = aliases.find(mat); alias != aliases.end()) mat = alias->second;
    if ((mat == AI_DEFAULT_MATERIAL_NAME || mat.empty()) && !default_material.empty())
      mat = default_material;
    for (std::size_t k = 0; k < material_names.size(); ++k)
      if (material_names[k] == mat) table_index[i] = static_cast<int>(k);
  }

  Mesh mesh;
  // Degenerate faces: area below this fraction of the bounding box's
  // squared diagonal (collinear or repeated vertices).
  double extent2 = 0.0;
  {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
    collect(scene, scene->mRootNode, aiMatrix4x4(), [&](const aiMesh* m, const aiMatrix4x4& tr) {
      for (unsigned v = 0; v < m->mNumVertices; ++v) {
        const aiVector3D p = tr * m->mVertices[v];
        const Eigen::Vector3d e(p.x, p.y, p.z);
        lo = lo.cwiseMin(e);
        hi = hi.cwiseMax(e);
      }
    });
    if (lo.allFinite() && hi.allFinite()) extent2 = (hi - lo).squaredNorm() * scale * scale;
  }
  const double min_area = 1e-12 * extent2;

  collect(scene, scene->mRootNode, aiMatrix4x4(), [&](const aiMesh* m, const aiMatrix4x4& tr) {
    if (!(m->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) return;  // points, lines
    const int mat = table_index[m->mMaterialIndex];
    if (mat < 0) {
      aiString name;
      scene->mMaterials[m->mMaterialIndex]->Get(AI_MATKEY_NAME, name);
      throw MeshError(path + ": material '" + name.C_Str() +
                      "' is not in the material table (known: " + join(material_names) + ")");
    }
    for (unsigned f = 0; f < m->mNumFaces; ++f) {
      const aiFace& face = m->mFaces[f];
      if (face.mNumIndices != 3) continue;
      Eigen::Vector3d v[3];
      for (int c = 0; c < 3; ++c) {
        const aiVector3D p = tr * m->mVertices[face.mIndices[c]];
        v[c] = Eigen::Vector3d(p.x, p.y, p.z) * scale;
      }
      const Eigen::Vector3d cross = (v[1] - v[0]).cross(v[2] - v[0]);
      const double area = 0.5 * cross.norm();
      if (!(area > min_area)) {
        ++mesh.dropped_faces;
        continue;
      }
      const Eigen::Vector3d normal = cross.normalized();
      const Eigen::Vector3d centroid = (v[0] + v[1] + v[2]) / 3.0;
      for (int c = 0; c < 3; ++c) {
        mesh.normals.push_back(normal[c]);
        mesh.centroids.push_back(centroid[c]);
      }
      for (int k = 0; k < 3; ++k)
        for (int c = 0; c < 3; ++c) mesh.corners.push_back(v[k][c]);
      mesh.areas.push_back(area);
      mesh.material.push_back(mat);
    }
  });
  if (mesh.areas.empty()) throw MeshError(path + ": the mesh has no triangles of non-zero area");
  // A closed mesh wound clockwise has a negative signed volume: flip it so
  // normals point outward. Open surfaces (volume ~ 0) keep their winding.
  double volume = 0.0;
  for (std::size_t j = 0; j < mesh.areas.size(); ++j)
    for (int c = 0; c < 3; ++c)
      volume += mesh.centroids[3 * j + c] * mesh.normals[3 * j + c] * mesh.areas[j] / 3.0;
  if (volume < -1e-6 * std::pow(extent2, 1.5)) {
    for (double& n : mesh.normals) n = -n;
    // Keep each triangle's winding with its normal.
    for (std::size_t j = 0; j < mesh.areas.size(); ++j)
      for (int c = 0; c < 3; ++c)
        std::swap(mesh.corners[9 * j + 3 + c], mesh.corners[9 * j + 6 + c]);
  }
  return mesh;
}

}  // namespace rsolc
