// Surface meshes through CGAL's polygon-soup readers (OFF, OBJ, PLY, STL). CGAL's headers stay in
// this file. CGAL reports failure without a line number, so on failure and for bad values found
// after reading we add the line where a text format keeps the offending vertex or face.
#include <CGAL/IO/polygon_soup_io.h>
#include <CGAL/Simple_cartesian.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "core/error.h"
#include "core/io/formats.h"
#include "core/io/text_reader.h"

namespace softmarch::io {
namespace {

using Point = CGAL::Simple_cartesian<double>::Point_3;

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

// The 1-based line of the k-th vertex (kind 'v') or face (kind 'f') record of a text OFF or OBJ
// file, or 0 when unknown (binary formats, PLY, STL).
std::size_t record_line(const std::string& text, const std::string& ext, char kind, std::size_t k) {
  std::istringstream in(text);
  std::string line;
  std::size_t n = 0, seen = 0, data = 0, nv = 0;
  bool header = false, counts = false;
  while (std::getline(in, line)) {
    ++n;
    const std::size_t a = line.find_first_not_of(" \t\r");
    if (a == std::string::npos || line[a] == '#') continue;
    if (ext == ".obj") {
      if (line[a] == kind && a + 1 < line.size() && (line[a + 1] == ' ' || line[a + 1] == '\t') && seen++ == k) return n;
    } else if (ext == ".off") {
      if (!header) {  // "OFF" alone, or "OFF nv nf ne" on one line
        header = true;
        if (line.compare(a, 3, "OFF") == 0) {
          const std::size_t b = line.find_first_not_of(" \t\r", a + 3);
          if (b == std::string::npos) continue;
          nv = std::strtoull(line.c_str() + b, nullptr, 10);
          counts = true;
          continue;
        }
      }
      if (!counts) {
        counts = true;
        nv = std::strtoull(line.c_str() + a, nullptr, 10);
        continue;
      }
      if ((kind == 'v' && data == k) || (kind == 'f' && data == nv + k)) return n;
      ++data;
    } else {
      return 0;
    }
  }
  return 0;
}

}  // namespace

Mesh read_surface(const std::string& path) {
  const std::string ext = lower_extension(path);
  if (ext != ".off" && ext != ".obj" && ext != ".ply" && ext != ".stl")
    throw InputError(path, 0, "unknown surface format '" + ext + "': expected .off, .obj, .ply or .stl");
  const std::string text = read_file(path);  // existence, directory and readability checks
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) throw InputError(path, 0, "empty file");

  std::vector<Point> points;
  std::vector<std::vector<std::size_t>> polygons;
  bool ok = false;
  try {
    ok = CGAL::IO::read_polygon_soup(path, points, polygons, CGAL::parameters::verbose(false));
  } catch (const std::exception& e) {
    throw InputError(path, 0, std::string("CGAL could not read the ") + ext + " file: " + e.what());
  }
  if (!ok) {
    if (ext == ".off") {
      // Say what is wrong where CGAL does not: check the counts against the file's contents.
      TextReader in(path);
      in.expect_line("the OFF header");
      std::size_t first = 0;
      if (in.tokens()[0] == "OFF") {
        if (in.tokens().size() == 1) in.expect_line("'<#vertices> <#faces> <#edges>'");
        else first = 1;
      }
      const long long nv = in.integer(first, "#vertices"), nf = in.integer(first + 1, "#faces");
      for (long long i = 0; i < nv; ++i) {
        in.expect_line("vertex " + std::to_string(i + 1) + " of " + std::to_string(nv));
        in.real(0, "x"), in.real(1, "y"), in.real(2, "z");
      }
      for (long long i = 0; i < nf; ++i) {
        in.expect_line("face " + std::to_string(i + 1) + " of " + std::to_string(nf));
        const long long c = in.integer(0, "corner count");
        if (c < 3 || static_cast<std::size_t>(c) + 1 > in.tokens().size())
          in.fail("a face needs at least 3 corners and as many indices as its count");
        for (long long j = 1; j <= c; ++j) {
          const long long v = in.integer(static_cast<std::size_t>(j), "vertex index");
          if (v < 0 || v >= nv) in.fail("vertex index " + std::to_string(v) + " out of range [0, " + std::to_string(nv) + ")");
        }
      }
    }
    if (ext == ".obj") {
      // Find the first bad "v" or "f" record (OBJ indices are 1-based; negative ones are relative).
      TextReader in(path);
      long long nv = 0;
      while (in.next_line()) {
        const auto& t = in.tokens();
        if (t[0] == "v") {
          in.real(1, "x"), in.real(2, "y"), in.real(3, "z");
          ++nv;
        } else if (t[0] == "f") {
          if (t.size() < 4) in.fail("a face needs at least 3 corners");
          for (std::size_t j = 1; j < t.size(); ++j) {
            const std::string_view corner = t[j].substr(0, t[j].find('/'));
            long long v = 0;
            const auto [ptr, ec] = std::from_chars(corner.data(), corner.data() + corner.size(), v);
            if (ec != std::errc() || ptr != corner.data() + corner.size())
              in.fail("expected a vertex index, got '" + std::string(t[j]) + "'");
            const long long abs_index = v < 0 ? nv + v + 1 : v;
            if (abs_index < 1 || abs_index > nv)
              in.fail("vertex index " + std::to_string(v) + " out of range: " + std::to_string(nv) + " vertices defined so far");
          }
        }
      }
    }
    throw InputError(path, 0, "CGAL could not read it as " + ext + " (truncated, wrong counts or malformed)");
  }

  Mesh mesh;
  mesh.vertices.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Point& p = points[i];
    const Vec3d v(p.x(), p.y(), p.z());
    if (!all_finite(v))
      throw InputError(path, record_line(text, ext, 'v', i), "vertex " + std::to_string(i) + " has a NaN or infinite coordinate");
    mesh.vertices.push_back(v);
  }
  for (std::size_t f = 0; f < polygons.size(); ++f) {
    const auto& poly = polygons[f];
    if (poly.size() < 3)
      throw InputError(path, record_line(text, ext, 'f', f), "face " + std::to_string(f) + " has " + std::to_string(poly.size()) + " corners, expected at least 3");
    for (std::size_t v : poly)
      if (v >= points.size())
        throw InputError(path, record_line(text, ext, 'f', f), "face " + std::to_string(f) + " refers to vertex " + std::to_string(v) + ", but there are " +
                                      std::to_string(points.size()) + " vertices");
    for (std::size_t j = 1; j + 1 < poly.size(); ++j)
      mesh.triangles.push_back({static_cast<int>(poly[0]), static_cast<int>(poly[j]), static_cast<int>(poly[j + 1])});
  }
  if (mesh.triangles.empty()) throw InputError(path, 0, "no faces: a surface mesh needs at least one triangle");
  return mesh;
}

void write_off(const std::string& path, const Mesh& mesh) {
  std::ostringstream out;
  out << std::setprecision(17) << "OFF\n" << mesh.vertices.size() << ' ' << mesh.triangles.size() << " 0\n";
  for (const Vec3d& p : mesh.vertices) out << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
  for (const auto& t : mesh.triangles) out << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
  write_file_atomic(path, out.str());
}

void write_obj(const std::string& path, const Mesh& mesh) {
  std::ostringstream out;
  out << std::setprecision(17);
  for (const Vec3d& p : mesh.vertices) out << "v " << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
  for (const auto& t : mesh.triangles) out << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
  write_file_atomic(path, out.str());
}

}  // namespace softmarch::io
