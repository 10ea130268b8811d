#include <gtest/gtest.h>

#include <cmath>

#include "rsolc/mesh.hpp"

namespace {
const std::string kData = RSOLC_TEST_DATA;
}

TEST(Mesh, LoadsTwoMaterialObj) {
  const auto mesh = rsolc::load_mesh(kData + "/two_materials.obj", {"metal", "paint"});
  ASSERT_EQ(mesh.n_facets(), 4u);
  EXPECT_EQ(mesh.dropped_faces, 0u);
  int paint = 0, metal = 0;
  for (std::size_t j = 0; j < 4; ++j) {
    EXPECT_NEAR(mesh.areas[j], 0.5, 1e-15);
    const double nz = mesh.normals[3 * j + 2];
    EXPECT_NEAR(std::abs(nz), 1.0, 1e-15);
    // paint faces up (+z), metal faces down.
    if (mesh.material[j] == 1) {
      ++paint;
      EXPECT_GT(nz, 0.0);
    } else {
      ++metal;
      EXPECT_LT(nz, 0.0);
    }
    EXPECT_NEAR(mesh.centroids[3 * j + 2], 0.0, 1e-15);
  }
  EXPECT_EQ(paint, 2);
  EXPECT_EQ(metal, 2);
}

TEST(Mesh, ScaleConvertsUnits) {
  const auto mesh = rsolc::load_mesh(kData + "/two_materials.obj", {"metal", "paint"}, 0.1);
  EXPECT_NEAR(mesh.areas[0], 0.005, 1e-16);
}

TEST(Mesh, DegenerateFaceIsDroppedAndCounted) {
  const auto mesh = rsolc::load_mesh(kData + "/degenerate.obj", {"paint"});
  EXPECT_EQ(mesh.n_facets(), 1u);
  EXPECT_EQ(mesh.dropped_faces, 1u);
  EXPECT_NEAR(mesh.areas[0], 0.5, 1e-15);
}

TEST(Mesh, UnknownMaterialNamesItAndTheKnownOnes) {
  try {
    rsolc::load_mesh(kData + "/unknown_material.obj", {"paint", "metal"});
    FAIL() << "expected MeshError";
  } catch (const rsolc::MeshError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("'kapton'"), std::string::npos) << what;
    EXPECT_NE(what.find("paint, metal"), std::string::npos) << what;
  }
}

TEST(Mesh, MissingFileIsAnError) {
  EXPECT_THROW(rsolc::load_mesh(kData + "/no_such_file.obj", {"paint"}), rsolc::MeshError);
}
