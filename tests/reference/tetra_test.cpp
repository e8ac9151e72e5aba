// The surface-to-tets pipeline: surface checks and repairs, quality measures, and the closed meshes
// of libcgal-demo's data with independent checks — volume against the surface's, orientation, no
// tet outside (CGAL's Side_of_triangle_mesh at every centroid) and boundary distance (CGAL's AABB
// tree). Tests that need the data skip with a message when it is not unpacked.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "conformance/conformance.h"
#include "core/error.h"
#include "core/io/formats.h"
#include "oracles/cgal/cgal.h"
#include "optimized/cpu/delaunay.h"
#include "reference/delaunay/delaunay.h"
#include "reference/tetra/tetra.h"

using namespace softmarch;

namespace {

std::string cgal_mesh(const std::string& name) { return std::string(SOFTMARCH_CGAL_DATA_DIR) + "/data/meshes/" + name; }

Mesh cube_mesh() {
  Mesh m;
  for (int i = 0; i < 8; ++i) m.vertices.emplace_back(i & 1, (i >> 1) & 1, (i >> 2) & 1);
  // Outward, counter-clockwise seen from outside.
  m.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                 {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return m;
}

std::string error_of(const Mesh& m) {
  try {
    ref::prepare_surface(m, "s.off", nullptr);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

const DelaunayBackend& backend(const char* name) {
  conform::register_all_backends();
  return *Registry::instance().find_delaunay(name);
}

}  // namespace

TEST(TetQuality, RegularTetAndSliver) {
  const double s = 1 / std::sqrt(2.0);
  const auto q = ref::tet_quality({-1, 0, -s}, {1, 0, -s}, {0, 1, s}, {0, -1, s});
  EXPECT_NEAR(q.radius_ratio, 1.0, 1e-12);
  EXPECT_NEAR(q.min_dihedral_deg, std::acos(1.0 / 3) * 180 / M_PI, 1e-9);
  const auto f = ref::tet_quality({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 1e-6});
  EXPECT_LT(f.radius_ratio, 1e-5);
  EXPECT_GT(f.max_dihedral_deg, 179.0);
}

TEST(WindingNumber, CubeInsideOutside) {
  const Mesh c = cube_mesh();
  EXPECT_NEAR(ref::winding_number(c, {0.5, 0.5, 0.5}), 1.0, 1e-12);
  EXPECT_NEAR(ref::winding_number(c, {0.9, 0.1, 0.2}), 1.0, 1e-12);
  EXPECT_NEAR(ref::winding_number(c, {1.5, 0.5, 0.5}), 0.0, 1e-12);
}

TEST(PrepareSurface, RefusesOpenNonManifoldAndInconsistentSurfaces) {
  Mesh open = cube_mesh();
  open.triangles.pop_back();
  EXPECT_NE(error_of(open).find("is not closed"), std::string::npos) << error_of(open);
  Mesh flipped = cube_mesh();
  std::swap(flipped.triangles[3][1], flipped.triangles[3][2]);
  EXPECT_NE(error_of(flipped).find("not consistently oriented"), std::string::npos) << error_of(flipped);
  Mesh two = cube_mesh();  // a second cube sharing the edge 5-7: that edge has four triangles
  const Mesh c = cube_mesh();
  for (const auto& p : c.vertices) two.vertices.push_back(p + Vec3d(1, 0, 1));
  for (auto f : c.triangles) two.triangles.push_back({f[0] + 8, f[1] + 8, f[2] + 8});
  EXPECT_NE(error_of(two).find("not a manifold"), std::string::npos) << error_of(two);
  Mesh flat = cube_mesh();
  flat.vertices.emplace_back(0.5, 0, 0);
  flat.triangles.push_back({0, 1, 8});
  EXPECT_NE(error_of(flat).find("zero area"), std::string::npos) << error_of(flat);
}

TEST(PrepareSurface, FillsSmallHolesOnlyWhenAsked) {
  Mesh open = cube_mesh();
  open.triangles.pop_back();  // a triangular hole
  EXPECT_NE(error_of(open).find("--fill-holes N closes holes"), std::string::npos) << error_of(open);
  std::vector<std::string> repairs;
  const Mesh closed = ref::prepare_surface(open, "s.off", &repairs, 3);
  EXPECT_NEAR(closed.signed_volume(), 1.0, 1e-15);
  ASSERT_EQ(repairs.size(), 1u);
  EXPECT_NE(repairs[0].find("filled 1 hole(s) of 3 edges"), std::string::npos) << repairs[0];
  Mesh square = cube_mesh();  // a square hole (two triangles gone) is more than 3 edges
  square.triangles.erase(square.triangles.begin(), square.triangles.begin() + 2);
  try {
    ref::prepare_surface(square, "s.off", nullptr, 3);
    ADD_FAILURE() << "a 4-edge hole was accepted with --fill-holes 3";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("a hole of more than 3 edges"), std::string::npos) << e.what();
  }
  EXPECT_NEAR(ref::prepare_surface(square, "s.off", nullptr, 4).signed_volume(), 1.0, 1e-15);
}

TEST(PrepareSurface, RepairsAreMadeAndReported) {
  Mesh m = cube_mesh();
  for (auto& f : m.triangles) std::swap(f[1], f[2]);  // inward
  m.vertices.emplace_back(5, 5, 5);                     // unused
  m.vertices.push_back(m.vertices[0]);                  // a duplicate of vertex 0, used below
  m.triangles[0][0] = 9;
  std::vector<std::string> repairs;
  const Mesh r = ref::prepare_surface(m, "s.off", &repairs);
  EXPECT_EQ(r.vertices.size(), 8u);
  EXPECT_NEAR(r.signed_volume(), 1.0, 1e-15);
  ASSERT_EQ(repairs.size(), 3u);
  EXPECT_NE(repairs[0].find("merged 1 duplicate"), std::string::npos);
  EXPECT_NE(repairs[1].find("dropped 1"), std::string::npos);
  EXPECT_NE(repairs[2].find("flipped"), std::string::npos);
}

TEST(Tetrahedralize, CubeIsFilledExactly) {
  const Mesh c = ref::prepare_surface(cube_mesh(), "cube", nullptr);
  for (int res : {0, 4}) {
    ref::TetraOptions o;
    o.interior_resolution = res;
    ref::TetraReport rep;
    const TetMesh t = ref::tetrahedralize(c, o, backend("reference"), &rep);
    EXPECT_NEAR(rep.tet_volume, 1.0, 1e-14) << res;
    EXPECT_EQ(rep.components, 1u);
    EXPECT_EQ(rep.inverted, 0u);
    EXPECT_EQ(rep.non_manifold_edges + rep.non_manifold_vertices, 0u);
    EXPECT_EQ(rep.surface_faces_kept, 1.0) << "a cube's faces are planar pairs; all survive here";
    EXPECT_EQ(t.faces.size(), res == 0 ? 12u : t.faces.size());
  }
}

// libcgal-demo's closed meshes through the whole pipeline, checked independently.
TEST(Tetrahedralize, CgalDemoMeshes) {
  if (!std::filesystem::exists(cgal_mesh("bunny00.off"))) GTEST_SKIP() << "libcgal-demo data not unpacked (scripts/fetch-fixtures.sh)";
  struct Want {
    const char* file;
    double volume_tolerance;  // |V_tets / V_surface − 1|
  };
  // 1% is the target for the bunny; these densely sampled organic surfaces all meet it
  // (measured: bunny 0.9985, elephant 0.9998, knot1 0.9995, knot 0.9989, bear 0.9993, eight 0.9931,
  // homer 0.9944). Coarse CAD meshes (beam.off, pyramid.off) do not: this is not constrained
  // Delaunay, and long thin surface triangles are replaced by tets that cut the corners.
  for (const Want w : {Want{"bunny00.off", 0.01}, Want{"elephant.off", 0.01}, Want{"knot1.off", 0.01},
                       Want{"knot.off", 0.01}, Want{"bear.off", 0.01}, Want{"eight.off", 0.01},
                       Want{"homer.off", 0.01}}) {
    SCOPED_TRACE(w.file);
    const Mesh raw = io::read_surface(cgal_mesh(w.file));
    const Mesh s = ref::prepare_surface(raw, w.file, nullptr);
    ASSERT_EQ(cgal::self_intersections(s), 0u);
    ref::TetraReport rep;
    const TetMesh t = ref::tetrahedralize(s, {}, backend("optimized"), &rep);
    EXPECT_NEAR(rep.tet_volume / rep.surface_volume, 1.0, w.volume_tolerance) << rep.summary();
    EXPECT_EQ(rep.inverted, 0u);
    EXPECT_EQ(rep.components, 1u) << rep.summary();
    EXPECT_EQ(rep.non_manifold_edges + rep.non_manifold_vertices, 0u) << rep.summary();
    // Inside: every centroid strictly inside or on the surface, by CGAL.
    const cgal::TriangleMeshOracle oracle(s);
    std::size_t outside = 0;
    for (const auto& tet : t.tets) {
      const Vec3d c = 0.25 * (t.vertices[tet[0]] + t.vertices[tet[1]] + t.vertices[tet[2]] + t.vertices[tet[3]]);
      outside += oracle.side(c) > 0;
    }
    EXPECT_EQ(outside, 0u);
    // Boundary distance: every boundary face's centroid lies within the longest surface edge of
    // the surface (its vertices are surface vertices or interior points, and it spans no farther).
    double longest = 0;
    for (const auto& f : s.triangles)
      for (int k = 0; k < 3; ++k) longest = std::max(longest, (s.vertices[f[k]] - s.vertices[f[(k + 1) % 3]]).norm());
    double worst = 0;
    std::size_t far = 0;
    for (const auto& f : t.faces) {
      const Vec3d c = (t.vertices[f[0]] + t.vertices[f[1]] + t.vertices[f[2]]) / 3;
      const double d = oracle.unsigned_distance(c);
      far += d > longest;
      worst = std::max(worst, d);
    }
    EXPECT_LE(worst, longest) << far << " of " << t.faces.size();
    for (std::size_t i = 0; i < t.tets.size(); ++i) ASSERT_GT(t.tet_volume(i), 0.0);
  }
}

TEST(InsideTest, AgreesWithCgalOnTheBunny) {
  if (!std::filesystem::exists(cgal_mesh("bunny00.off"))) GTEST_SKIP() << "libcgal-demo data not unpacked (scripts/fetch-fixtures.sh)";
  const Mesh s = ref::prepare_surface(io::read_surface(cgal_mesh("bunny00.off")), "bunny00.off", nullptr);
  const ref::InsideTest ours(s);
  const cgal::TriangleMeshOracle theirs(s);
  std::mt19937_64 rng(3);
  const Aabb b = s.bounds();
  std::uniform_real_distribution<double> u(0, 1);
  std::size_t wrong = 0, inside = 0;
  for (int i = 0; i < 20000; ++i) {
    const Vec3d p = b.lo + b.extent().cwiseProduct(Vec3d(u(rng), u(rng), u(rng)));
    const int side = theirs.side(p);
    if (side == 0) continue;
    inside += side < 0;
    if (ours.inside(p) != (side < 0)) {
      ++wrong;
      ADD_FAILURE() << "seed 3, point " << i << " (" << p.x() << ", " << p.y() << ", " << p.z() << "): CGAL side " << side;
    }
  }
  EXPECT_EQ(wrong, 0u);
  EXPECT_GT(inside, 1000u);
}

TEST(Tetrahedralize, RefusesSelfIntersectingAndNonManifoldDemoMeshes) {
  if (!std::filesystem::exists(cgal_mesh("camel.off"))) GTEST_SKIP() << "libcgal-demo data not unpacked (scripts/fetch-fixtures.sh)";
  const Mesh camel = ref::prepare_surface(io::read_surface(cgal_mesh("camel.off")), "camel.off", nullptr);
  EXPECT_GT(cgal::self_intersections(camel), 0u);
  EXPECT_NE(error_of(io::read_surface(cgal_mesh("cow.off"))).find("not a manifold"), std::string::npos);
}

// libcgal-demo's ChineseDragon has 2 holes and 38 self-intersecting triangle pairs. With its holes
// filled and CGAL's experimental remove_self_intersections (softmarch tetra --fill-holes 8
// --repair-self-intersections) it becomes a closed, intersection-free dragon to tetrahedralize.
TEST(Tetrahedralize, ChineseDragonAfterRepairs) {
  if (!std::filesystem::exists(cgal_mesh("ChineseDragon-10kv.off"))) GTEST_SKIP() << "libcgal-demo data not unpacked (scripts/fetch-fixtures.sh)";
  std::vector<std::string> repairs;
  const Mesh holes = ref::prepare_surface(io::read_surface(cgal_mesh("ChineseDragon-10kv.off")), "dragon", &repairs, 8);
  EXPECT_EQ(cgal::self_intersections(holes), 38u);
  bool fixed = false;
  const Mesh s = ref::prepare_surface(cgal::remove_self_intersections(holes, &fixed), "dragon", nullptr);
  EXPECT_TRUE(fixed);
  ASSERT_EQ(cgal::self_intersections(s), 0u);
  ref::TetraReport rep;
  const TetMesh t = ref::tetrahedralize(s, {}, backend("optimized"), &rep);
  EXPECT_NEAR(rep.tet_volume / rep.surface_volume, 1.0, 0.01) << rep.summary();
  EXPECT_EQ(rep.inverted, 0u);
  const cgal::TriangleMeshOracle oracle(s);
  std::size_t outside = 0;
  for (const auto& tet : t.tets)
    outside += oracle.side(0.25 * (t.vertices[tet[0]] + t.vertices[tet[1]] + t.vertices[tet[2]] + t.vertices[tet[3]])) > 0;
  EXPECT_EQ(outside, 0u);
}

TEST(Tetrahedralize, SameTetsWhicheverDelaunayTwinOnTheElephant) {
  if (!std::filesystem::exists(cgal_mesh("elephant.off"))) GTEST_SKIP() << "libcgal-demo data not unpacked (scripts/fetch-fixtures.sh)";
  const Mesh s = ref::prepare_surface(io::read_surface(cgal_mesh("elephant.off")), "elephant.off", nullptr);
  const TetMesh a = ref::tetrahedralize(s, {}, backend("reference"), nullptr);
  const TetMesh b = ref::tetrahedralize(s, {}, backend("optimized"), nullptr);
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.tets, b.tets);  // the same tets in the same order: the output is backend-independent
}

TEST(Tetrahedralize, SameTetsWithEveryExactDelaunayBackendOnTheCube) {
  const Mesh c = ref::prepare_surface(cube_mesh(), "cube", nullptr);
  ref::TetraOptions o;
  o.interior_resolution = 3;
  const TetMesh a = ref::tetrahedralize(c, o, backend("reference"), nullptr);
  const TetMesh b = ref::tetrahedralize(c, o, backend("optimized"), nullptr);
  EXPECT_EQ(canonical_tets(a.tets), canonical_tets(b.tets));
}
