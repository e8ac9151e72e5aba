// .xyz point files: "x y z" per line, optionally followed by a normal "nx ny nz" (ignored).
#include <iomanip>
#include <sstream>

#include "core/error.h"
#include "core/io/formats.h"
#include "core/io/text_reader.h"

namespace softmarch::io {

std::vector<Vec3d> read_xyz(const std::string& path) {
  TextReader in(path);
  std::vector<Vec3d> points;
  while (in.next_line()) {
    const std::size_t n = in.tokens().size();
    if (n != 3 && n != 6)
      in.fail("expected 3 values (x y z) or 6 (x y z nx ny nz), got " + std::to_string(n));
    points.emplace_back(in.real(0, "x"), in.real(1, "y"), in.real(2, "z"));
    for (std::size_t i = 3; i < n; ++i) (void)in.real(i, "normal component");
  }
  if (points.empty()) throw InputError(path, 0, "no points (empty file?)");
  return points;
}

void write_xyz(const std::string& path, const std::vector<Vec3d>& points) {
  std::ostringstream out;
  out << std::setprecision(17);
  for (const Vec3d& p : points) out << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
  write_file_atomic(path, out.str());
}

}  // namespace softmarch::io
