// TetGen .node / .ele / .face (https://wias-berlin.de/software/tetgen/fformats.html).
// .node: "<#points> <dim=3> <#attributes> <#boundary markers (0|1)>", then
//        "<index> <x> <y> <z> [attributes] [marker]".
// .ele:  "<#tets> <nodes per tet (4|10)> <#attributes>", then "<index> <n1> <n2> <n3> <n4> ...".
// .face: "<#faces> <#boundary markers (0|1)>", then "<index> <n1> <n2> <n3> [marker]".
// The numbering base (0 or 1) is the first index of .node, and .ele/.face use it too. Only the
// first four nodes of a 10-node tet are read (the corners).
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "core/error.h"
#include "core/io/formats.h"
#include "core/io/text_reader.h"

namespace softmarch::io {
namespace {

std::string strip_extension(const std::string& p) {
  for (const char* ext : {".node", ".ele", ".face"}) {
    const std::string e(ext);
    if (p.size() > e.size() && p.compare(p.size() - e.size(), e.size(), e) == 0)
      return p.substr(0, p.size() - e.size());
  }
  return p;
}

long long count_field(TextReader& in, std::size_t i, const char* what, long long max = 1LL << 31) {
  const long long v = in.integer(i, what);
  if (v < 0 || v > max) in.fail(std::string(what) + " must be between 0 and " + std::to_string(max) + ", got " + std::to_string(v));
  return v;
}

int node_index(TextReader& in, std::size_t col, long long base, std::size_t nv) {
  const long long i = in.integer(col, "node index");
  if (i < base || i - base >= static_cast<long long>(nv))
    in.fail("node index " + std::to_string(i) + " out of range: the .node file has " + std::to_string(nv) +
            " points numbered from " + std::to_string(base));
  return static_cast<int>(i - base);
}

// n element lines "<index> <node 1> ... <node N> [more columns]" (cols values each), indices
// consecutive from the file's base; nothing may follow them.
template <std::size_t N>
std::vector<std::array<int, N>> read_elements(TextReader& in, long long n, std::size_t cols, long long base, std::size_t nv,
                                              const std::string& what, const std::string& plural) {
  std::vector<std::array<int, N>> out;
  out.reserve(static_cast<std::size_t>(std::min<long long>(n, 1 << 24)));
  for (long long i = 0; i < n; ++i) {
    in.expect_line(what + " " + std::to_string(i + 1) + " of " + std::to_string(n));
    if (in.tokens().size() != cols)
      in.fail("expected " + std::to_string(cols) + " values, got " + std::to_string(in.tokens().size()));
    const long long idx = in.integer(0, "index");
    if (idx != base + i) in.fail("expected " + what + " index " + std::to_string(base + i) + ", got " + std::to_string(idx));
    std::array<int, N> e{};
    for (std::size_t k = 0; k < N; ++k) e[k] = node_index(in, 1 + k, base, nv);
    out.push_back(e);
  }
  if (in.next_line()) in.fail("more " + plural + " than the header's " + std::to_string(n));
  return out;
}

}  // namespace

TetMesh read_tetgen(const std::string& base_or_node_path) {
  const std::string base = strip_extension(base_or_node_path);
  TetMesh mesh;
  long long index_base = 0;

  {  // .node
    TextReader in(base + ".node");
    in.expect_line("the .node header '<#points> 3 <#attributes> <#markers>'");
    if (in.tokens().size() < 1 || in.tokens().size() > 4) in.fail("expected a header of 1 to 4 integers");
    const long long n = count_field(in, 0, "#points");
    const long long dim = in.tokens().size() > 1 ? in.integer(1, "dimension") : 3;
    const long long nattr = in.tokens().size() > 2 ? count_field(in, 2, "#attributes", 1000) : 0;
    const long long nmark = in.tokens().size() > 3 ? count_field(in, 3, "#boundary markers", 1) : 0;
    if (dim != 3) in.fail("dimension must be 3, got " + std::to_string(dim));
    if (n == 0) in.fail("the .node file declares 0 points");
    mesh.vertices.reserve(static_cast<std::size_t>(std::min<long long>(n, 1 << 24)));
    const std::size_t cols = static_cast<std::size_t>(4 + nattr + nmark);
    for (long long i = 0; i < n; ++i) {
      in.expect_line("point " + std::to_string(i + 1) + " of " + std::to_string(n));
      if (in.tokens().size() != cols)
        in.fail("expected " + std::to_string(cols) + " values (index x y z" + (nattr ? " attributes" : "") +
                (nmark ? " marker" : "") + "), got " + std::to_string(in.tokens().size()));
      const long long idx = in.integer(0, "point index");
      if (i == 0) {
        if (idx != 0 && idx != 1) in.fail("the first point index must be 0 or 1, got " + std::to_string(idx));
        index_base = idx;
      } else if (idx != index_base + i) {
        in.fail("expected point index " + std::to_string(index_base + i) + ", got " + std::to_string(idx));
      }
      mesh.vertices.emplace_back(in.real(1, "x"), in.real(2, "y"), in.real(3, "z"));
    }
    if (in.next_line()) in.fail("more points than the header's " + std::to_string(n));
  }

  {  // .ele
    TextReader in(base + ".ele");
    in.expect_line("the .ele header '<#tets> <4|10> <#attributes>'");
    if (in.tokens().size() < 1 || in.tokens().size() > 3) in.fail("expected a header of 1 to 3 integers");
    const long long n = count_field(in, 0, "#tetrahedra");
    const long long npt = in.tokens().size() > 1 ? in.integer(1, "nodes per tetrahedron") : 4;
    const long long nattr = in.tokens().size() > 2 ? count_field(in, 2, "#attributes", 1000) : 0;
    if (npt != 4 && npt != 10) in.fail("nodes per tetrahedron must be 4 or 10, got " + std::to_string(npt));
    mesh.tets = read_elements<4>(in, n, static_cast<std::size_t>(1 + npt + nattr), index_base, mesh.vertices.size(),
                                 "tetrahedron", "tetrahedra");
  }

  if (std::filesystem::exists(base + ".face")) {  // optional
    TextReader in(base + ".face");
    in.expect_line("the .face header '<#faces> <#markers>'");
    if (in.tokens().size() < 1 || in.tokens().size() > 2) in.fail("expected a header of 1 or 2 integers");
    const long long n = count_field(in, 0, "#faces");
    const long long nmark = in.tokens().size() > 1 ? count_field(in, 1, "#boundary markers", 1) : 0;
    mesh.faces = read_elements<3>(in, n, static_cast<std::size_t>(4 + nmark), index_base, mesh.vertices.size(), "face",
                                  "faces");
  }
  return mesh;
}

void write_ele(const std::string& path, const std::vector<std::array<int, 4>>& tets) {
  std::ostringstream ele;
  ele << tets.size() << " 4 0\n";
  for (std::size_t i = 0; i < tets.size(); ++i) {
    const auto& t = tets[i];
    ele << i << ' ' << t[0] << ' ' << t[1] << ' ' << t[2] << ' ' << t[3] << '\n';
  }
  write_file_atomic(path, ele.str());
}

void write_tetgen(const std::string& base_in, const TetMesh& mesh) {
  const std::string base = strip_extension(base_in);
  std::ostringstream node, ele, face;
  node << std::setprecision(17) << mesh.vertices.size() << " 3 0 0\n";
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Vec3d& p = mesh.vertices[i];
    node << i << ' ' << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
  }
  ele << mesh.tets.size() << " 4 0\n";
  for (std::size_t i = 0; i < mesh.tets.size(); ++i) {
    const auto& t = mesh.tets[i];
    ele << i << ' ' << t[0] << ' ' << t[1] << ' ' << t[2] << ' ' << t[3] << '\n';
  }
  face << mesh.faces.size() << " 0\n";
  for (std::size_t i = 0; i < mesh.faces.size(); ++i) {
    const auto& f = mesh.faces[i];
    face << i << ' ' << f[0] << ' ' << f[1] << ' ' << f[2] << '\n';
  }
  write_file_atomic(base + ".node", node.str());
  write_file_atomic(base + ".ele", ele.str());
  write_file_atomic(base + ".face", face.str());
}

}  // namespace softmarch::io
