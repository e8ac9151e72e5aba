// The real meshes: libcgal-demo's data (unpacked by scripts/fetch-fixtures.sh) and the Ten Minute
// Physics anchors in ../shared. Each test skips with a message when its data is absent.
#include <gtest/gtest.h>

#include <filesystem>

#include "core/io/formats.h"
#include "test_util.h"

using namespace softmarch;

namespace {
std::string cgal_mesh(const std::string& name) {
  return std::string(SOFTMARCH_CGAL_DATA_DIR) + "/data/meshes/" + name;
}
}  // namespace

TEST(Fixtures, CgalDemoSphereIsTheSameInOffPlyAndStl) {
  if (!std::filesystem::exists(cgal_mesh("sphere.off"))) GTEST_SKIP() << "libcgal-demo data not unpacked (scripts/fetch-fixtures.sh)";
  const Mesh off = io::read_surface(cgal_mesh("sphere.off"));
  const Mesh ply = io::read_surface(cgal_mesh("sphere.ply"));
  const Mesh stl = io::read_surface(cgal_mesh("sphere.stl"));
  EXPECT_EQ(off.triangles.size(), ply.triangles.size());
  EXPECT_EQ(off.triangles.size(), stl.triangles.size());
  // STL stores floats: the volumes agree to float precision of the coordinates.
  EXPECT_NEAR(std::abs(off.signed_volume()), std::abs(ply.signed_volume()), 1e-6 * std::abs(off.signed_volume()));
  EXPECT_NEAR(std::abs(off.signed_volume()), std::abs(stl.signed_volume()), 1e-5 * std::abs(off.signed_volume()));
}

TEST(Fixtures, CgalDemoBunnyAndElephantRead) {
  if (!std::filesystem::exists(cgal_mesh("bunny00.off"))) GTEST_SKIP() << "libcgal-demo data not unpacked (scripts/fetch-fixtures.sh)";
  for (const char* m : {"bunny00.off", "elephant.off", "ChineseDragon-10kv.off"}) {
    SCOPED_TRACE(m);
    const Mesh mesh = io::read_surface(cgal_mesh(m));
    EXPECT_GT(mesh.triangles.size(), 1000u);
    EXPECT_TRUE(mesh.bounds().bounded());
  }
}

TEST(Fixtures, TenMinutePhysicsBunnyAnchor) {
  const std::string dir = test::shared_dir();
  if (dir.empty()) GTEST_SKIP() << "../shared is absent: the anchor cross-check is skipped";
  const TetMesh m = io::read_tetgen(dir + "/anchors/tmp-bunny/bunny_tet");
  EXPECT_EQ(m.vertices.size(), 333u);
  EXPECT_EQ(m.tets.size(), 1351u);
  double volume = 0;
  for (std::size_t t = 0; t < m.tets.size(); ++t) {
    ASSERT_GT(m.tet_volume(t), 0) << "tet " << t << " is not positively oriented";
    volume += m.tet_volume(t);
  }
  EXPECT_NEAR(volume, 0.158635, 1e-5);  // the anchor README's total volume (6 digits)
  const Mesh surface = io::read_surface(dir + "/anchors/tmp-bunny/bunny_tet_surface.obj");
  EXPECT_EQ(surface.triangles.size(), 456u);
}
