// Legacy VTK 2.0 ASCII output, for ParaView. Cell type 10 = VTK_TETRA, 5 = VTK_TRIANGLE.
#include <iomanip>
#include <sstream>

#include "core/io/formats.h"

namespace softmarch::io {
namespace {
void points(std::ostringstream& out, const std::vector<Vec3d>& vs) {
  out << "POINTS " << vs.size() << " double\n";
  for (const Vec3d& p : vs) out << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
}
}  // namespace

void write_vtk(const std::string& path, const TetMesh& mesh) {
  std::ostringstream out;
  out << std::setprecision(17) << "# vtk DataFile Version 2.0\nsoftmarch tetrahedral mesh\nASCII\n"
      << "DATASET UNSTRUCTURED_GRID\n";
  points(out, mesh.vertices);
  out << "CELLS " << mesh.tets.size() << ' ' << mesh.tets.size() * 5 << '\n';
  for (const auto& t : mesh.tets) out << "4 " << t[0] << ' ' << t[1] << ' ' << t[2] << ' ' << t[3] << '\n';
  out << "CELL_TYPES " << mesh.tets.size() << '\n';
  for (std::size_t i = 0; i < mesh.tets.size(); ++i) out << "10\n";
  write_file_atomic(path, out.str());
}

void write_vtk(const std::string& path, const Mesh& mesh) {
  std::ostringstream out;
  out << std::setprecision(17) << "# vtk DataFile Version 2.0\nsoftmarch surface\nASCII\nDATASET POLYDATA\n";
  points(out, mesh.vertices);
  out << "POLYGONS " << mesh.triangles.size() << ' ' << mesh.triangles.size() * 4 << '\n';
  for (const auto& t : mesh.triangles) out << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
  write_file_atomic(path, out.str());
}

}  // namespace softmarch::io
