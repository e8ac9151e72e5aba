// Readers and writers: round trips, and every bad input the foundation issue lists — truncated and
// empty files, NaN/inf coordinates, indices out of range, wrong counts, a directory, a missing
// file — each must throw InputError naming the file (and the line where the format has lines).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "core/error.h"
#include "core/io/formats.h"
#include "core/io/text_reader.h"
#include "test_util.h"

using namespace softmarch;
using softmarch::test::TempDir;

namespace {

// Expects `f` to throw InputError whose message contains every one of `parts`.
template <class F>
void expect_input_error(F&& f, std::initializer_list<std::string> parts) {
  try {
    f();
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "message: " << msg << "\nmissing: " << p;
  }
}

}  // namespace

TEST(Xyz, RoundTrip) {
  TempDir t;
  const std::vector<Vec3d> pts{{0, 0, 0}, {1.5, -2, 3.25}, {1e-300, 1e300, -0.1}};
  io::write_xyz(t.path("p.xyz"), pts);
  EXPECT_EQ(io::read_xyz(t.path("p.xyz")), pts);
}

TEST(Xyz, CommentsBlankLinesAndNormals) {
  TempDir t;
  const auto p = t.write("p.xyz", "# header\n\n1 2 3\n  4 5 6  # trailing\n7 8 9 0 0 1\n");
  const auto pts = io::read_xyz(p);
  ASSERT_EQ(pts.size(), 3u);
  EXPECT_EQ(pts[2], Vec3d(7, 8, 9));
}

TEST(Xyz, BadInputs) {
  TempDir t;
  expect_input_error([&] { io::read_xyz(t.path("missing.xyz")); }, {"missing.xyz", "does not exist"});
  expect_input_error([&] { io::read_xyz(t.path("")); }, {"is a directory"});
  expect_input_error([&] { io::read_xyz(t.write("e.xyz", "")); }, {"e.xyz", "no points"});
  expect_input_error([&] { io::read_xyz(t.write("n.xyz", "1 2 3\n1 nan 3\n")); }, {"n.xyz:2", "y"});
  expect_input_error([&] { io::read_xyz(t.write("i.xyz", "1 2 3\ninf 2 3\n")); }, {"i.xyz:2"});
  expect_input_error([&] { io::read_xyz(t.write("o.xyz", "1 2 3\n1e999 2 3\n")); }, {"o.xyz:2"});
  expect_input_error([&] { io::read_xyz(t.write("c.xyz", "1 2\n")); }, {"c.xyz:1", "expected 3 values"});
  expect_input_error([&] { io::read_xyz(t.write("w.xyz", "1 2 x\n")); }, {"w.xyz:1", "'x'"});
  expect_input_error([&] { io::read_xyz(t.write("tr.xyz", "1 2 3\n4 5")); }, {"tr.xyz:2"});
}

TEST(TetGen, RoundTripZeroBased) {
  TempDir t;
  TetMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  m.tets = {{0, 1, 2, 3}};
  m.faces = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  io::write_tetgen(t.path("m"), m);
  const TetMesh r = io::read_tetgen(t.path("m.node"));
  EXPECT_EQ(r.vertices, m.vertices);
  EXPECT_EQ(r.tets, m.tets);
  EXPECT_EQ(r.faces, m.faces);
  EXPECT_NEAR(r.tet_volume(0), 1.0 / 6.0, 1e-15);
}

TEST(TetGen, OneBasedWithAttributesAndMarkers) {
  TempDir t;
  t.write("m.node", "# one-based\n4 3 1 1\n1 0 0 0 9 1\n2 1 0 0 9 1\n3 0 1 0 9 0\n4 0 0 1 9 0\n");
  t.write("m.ele", "1 4 0\n1 1 2 3 4\n");
  const TetMesh r = io::read_tetgen(t.path("m"));
  ASSERT_EQ(r.tets.size(), 1u);
  EXPECT_EQ(r.tets[0], (std::array<int, 4>{0, 1, 2, 3}));
  EXPECT_TRUE(r.faces.empty());
}

TEST(TetGen, BadInputs) {
  TempDir t;
  const std::string ele = "1 4 0\n0 0 1 2 3\n";
  t.write("ok.ele", ele);
  expect_input_error([&] { io::read_tetgen(t.path("none")); }, {"none.node", "does not exist"});
  t.write("empty.node", "");
  expect_input_error([&] { io::read_tetgen(t.path("empty")); }, {"empty.node", "unexpected end of file"});
  t.write("trunc.node", "4 3 0 0\n0 0 0 0\n1 1 0 0\n");
  expect_input_error([&] { io::read_tetgen(t.path("trunc")); }, {"trunc.node:3", "point 3 of 4"});
  t.write("nan.node", "4 3 0 0\n0 0 0 0\n1 nan 0 0\n2 0 1 0\n3 0 0 1\n");
  expect_input_error([&] { io::read_tetgen(t.path("nan")); }, {"nan.node:3"});
  t.write("inf.node", "4 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 inf 0\n3 0 0 1\n");
  expect_input_error([&] { io::read_tetgen(t.path("inf")); }, {"inf.node:4"});
  t.write("more.node", "1 3 0 0\n0 0 0 0\n1 1 0 0\n");
  expect_input_error([&] { io::read_tetgen(t.path("more")); }, {"more.node:3", "more points"});
  t.write("dim.node", "4 2 0 0\n");
  expect_input_error([&] { io::read_tetgen(t.path("dim")); }, {"dim.node:1", "dimension must be 3"});
  t.write("idx.node", "2 3 0 0\n0 0 0 0\n5 1 0 0\n");
  expect_input_error([&] { io::read_tetgen(t.path("idx")); }, {"idx.node:3", "expected point index 1"});
  t.write("cols.node", "1 3 0 0\n0 0 0\n");
  expect_input_error([&] { io::read_tetgen(t.path("cols")); }, {"cols.node:2", "expected 4 values"});
  const std::string node = "4 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n";
  t.write("range.node", node);
  t.write("range.ele", "1 4 0\n0 0 1 2 4\n");
  expect_input_error([&] { io::read_tetgen(t.path("range")); }, {"range.ele:2", "node index 4 out of range"});
  t.write("neg.node", node);
  t.write("neg.ele", "1 4 0\n0 0 1 -1 2\n");
  expect_input_error([&] { io::read_tetgen(t.path("neg")); }, {"neg.ele:2", "out of range"});
  t.write("count.node", node);
  t.write("count.ele", "2 4 0\n0 0 1 2 3\n");
  expect_input_error([&] { io::read_tetgen(t.path("count")); }, {"count.ele", "tetrahedron 2 of 2"});
  t.write("noele.node", node);
  expect_input_error([&] { io::read_tetgen(t.path("noele")); }, {"noele.ele", "does not exist"});
  t.write("face.node", node);
  t.write("face.ele", ele);
  t.write("face.face", "1 0\n0 0 1 9\n");
  expect_input_error([&] { io::read_tetgen(t.path("face")); }, {"face.face:2", "out of range"});
  t.write("huge.node", "99999999999 3 0 0\n");
  expect_input_error([&] { io::read_tetgen(t.path("huge")); }, {"huge.node:1", "#points"});
}

TEST(Surface, ReadsEveryFormat) {
  TempDir t;
  Mesh tet;
  tet.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  tet.triangles = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  io::write_off(t.path("t.off"), tet);
  io::write_obj(t.path("t.obj"), tet);
  t.write("t.ply",
          "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
          "element face 4\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n"
          "3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n");
  t.write("t.stl",
          "solid t\nfacet normal 0 0 -1\nouter loop\nvertex 0 0 0\nvertex 0 1 0\nvertex 1 0 0\nendloop\nendfacet\n"
          "facet normal 0 -1 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 0 1\nendloop\nendfacet\n"
          "facet normal 1 1 1\nouter loop\nvertex 1 0 0\nvertex 0 1 0\nvertex 0 0 1\nendloop\nendfacet\n"
          "facet normal -1 0 0\nouter loop\nvertex 0 0 0\nvertex 0 0 1\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n");
  for (const char* f : {"t.off", "t.obj", "t.ply", "t.stl"}) {
    SCOPED_TRACE(f);
    const Mesh m = io::read_surface(t.path(f));
    EXPECT_EQ(m.triangles.size(), 4u);
    EXPECT_NEAR(m.signed_volume(), 1.0 / 6.0, 1e-7);
  }
}

TEST(Surface, QuadsAreTriangulated) {
  TempDir t;
  const auto p = t.write("q.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
  EXPECT_EQ(io::read_surface(p).triangles.size(), 2u);
}

TEST(Surface, BadInputs) {
  TempDir t;
  expect_input_error([&] { io::read_surface(t.path("missing.off")); }, {"missing.off", "does not exist"});
  std::filesystem::create_directories(t.path("dir.off"));
  expect_input_error([&] { io::read_surface(t.path("dir.off")); }, {"dir.off", "is a directory"});
  expect_input_error([&] { io::read_surface(t.write("e.off", "")); }, {"e.off", "empty file"});
  expect_input_error([&] { io::read_surface(t.write("x.abc", "1")); }, {"x.abc", "unknown surface format"});
  expect_input_error([&] { io::read_surface(t.write("tr.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n")); }, {"tr.off"});
  expect_input_error([&] { io::read_surface(t.write("nan.off", "OFF\n3 1 0\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n")); },
                     {"nan.off"});
  expect_input_error([&] { io::read_surface(t.write("r.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n")); }, {"r.off"});
  expect_input_error([&] { io::read_surface(t.write("nf.off", "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n")); }, {"nf.off"});
  expect_input_error([&] { io::read_surface(t.write("o.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")); },
                     {"o.obj:4", "vertex index 9 out of range"});
  expect_input_error([&] { io::read_surface(t.write("n.obj", "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n")); }, {"n.obj:2", "y"});
  expect_input_error([&] { io::read_surface(t.write("s.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/2\n")); },
                     {"s.obj:4", "expected at least 3"});
  expect_input_error([&] { io::read_surface(t.write("e.obj", "# nothing\n")); }, {"e.obj"});
  expect_input_error([&] { io::read_surface(t.write("b.stl", std::string(84, '\0') + "xx")); }, {"b.stl"});
  expect_input_error([&] { io::read_surface(t.write("t.ply", "ply\nformat ascii 1.0\nelement vertex 3\n")); }, {"t.ply"});
}

TEST(Vtk, WritesTetsAndTriangles) {
  TempDir t;
  TetMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  m.tets = {{0, 1, 2, 3}};
  io::write_vtk(t.path("m.vtk"), m);
  const std::string s = io::read_file(t.path("m.vtk"));
  EXPECT_NE(s.find("CELL_TYPES 1\n10\n"), std::string::npos);
  Mesh tri;
  tri.vertices = m.vertices;
  tri.triangles = {{0, 1, 2}};
  io::write_vtk(t.path("s.vtk"), tri);
  EXPECT_NE(io::read_file(t.path("s.vtk")).find("POLYGONS 1 4"), std::string::npos);
}

TEST(Png, RoundTripAndBadInputs) {
  TempDir t;
  Image img(5, 3, 3);
  for (std::size_t i = 0; i < img.data.size(); ++i) img.data[i] = static_cast<float>(i % 256) / 255.0f;
  io::write_png(t.path("a.png"), img);
  const Image r = io::read_png(t.path("a.png"));
  ASSERT_EQ(r.width, 5);
  ASSERT_EQ(r.height, 3);
  ASSERT_EQ(r.channels, 3);
  for (std::size_t i = 0; i < img.data.size(); ++i) EXPECT_FLOAT_EQ(r.data[i], img.data[i]);
  expect_input_error([&] { io::read_png(t.path("none.png")); }, {"none.png", "does not exist"});
  expect_input_error([&] { io::read_png(t.write("e.png", "")); }, {"e.png", "not a PNG"});
  const std::string bytes = io::read_file(t.path("a.png"));
  expect_input_error([&] { io::read_png(t.write("tr.png", bytes.substr(0, bytes.size() / 2))); }, {"tr.png", "bad PNG"});
  expect_input_error([&] { io::write_png(t.path("x.png"), Image(2, 2, 5)); }, {"x.png", "5 channels"});
}

TEST(Pfm, RoundTripKeepsInfinityAndRowOrder) {
  TempDir t;
  Image d(3, 2, 1);
  d.at(0, 0) = 1.5f;  // top-left
  d.at(2, 1) = std::numeric_limits<float>::infinity();
  io::write_pfm(t.path("d.pfm"), d);
  const std::string raw = io::read_file(t.path("d.pfm"));
  ASSERT_EQ(raw.substr(0, 12), "Pf\n3 2\n-1.0\n");
  float first_stored;  // the PFM stores the bottom row first: its first pixel is (0, 1)
  std::memcpy(&first_stored, raw.data() + 12, 4);
  EXPECT_EQ(first_stored, d.at(0, 1));
  const Image r = io::read_pfm(t.path("d.pfm"));
  EXPECT_EQ(r.data, d.data);
  Image c(2, 2, 3, 0.25f);
  io::write_pfm(t.path("c.pfm"), c);
  EXPECT_EQ(io::read_pfm(t.path("c.pfm")).data, c.data);
}

TEST(Pfm, BadInputs) {
  TempDir t;
  expect_input_error([&] { io::read_pfm(t.path("none.pfm")); }, {"none.pfm", "does not exist"});
  expect_input_error([&] { io::read_pfm(t.write("e.pfm", "")); }, {"e.pfm", "truncated header"});
  expect_input_error([&] { io::read_pfm(t.write("m.pfm", "P6\n1 1\n-1\n")); }, {"m.pfm:1", "'PF' or 'Pf'"});
  expect_input_error([&] { io::read_pfm(t.write("d.pfm", "Pf\n-1 1\n-1\n")); }, {"d.pfm:2"});
  expect_input_error([&] { io::read_pfm(t.write("s.pfm", "Pf\n1 1\nabc\n")); }, {"s.pfm:3"});
  expect_input_error([&] { io::read_pfm(t.write("tr.pfm", "Pf\n2 2\n-1\nabcd")); }, {"tr.pfm", "expected 16 bytes"});
}

TEST(Atomic, NothingHalfWrittenIntoADirectory) {
  TempDir t;
  std::filesystem::create_directories(t.path("d"));
  EXPECT_THROW(io::write_file_atomic(t.path("d"), "x"), InputError);
  EXPECT_THROW(io::write_file_atomic(t.path("nodir/x.txt"), "x"), InputError);
}
