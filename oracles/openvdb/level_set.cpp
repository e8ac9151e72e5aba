// softmarch/oracles/openvdb/level_set.cpp — see level_set.h.
#include "oracles/openvdb/level_set.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <openvdb/version.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <sstream>

#include "reference/sdf/sdf.h"

namespace softmarch::vdb {

ObjectMesher level_set_mesher() {
  return [](const SdfNode& object, std::string* why) { return level_set_mesh(object, 0.0, why); };
}

std::string version() { return std::string("OpenVDB ") + OPENVDB_LIBRARY_VERSION_STRING; }

std::optional<Tessellation> level_set_mesh(const SdfNode& object, double voxel, std::string* why, LevelSetStats* stats) {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
  auto fail = [&](const std::string& w) {
    if (why) *why = object.pointer + ": " + w;
    return std::nullopt;
  };
  const Aabb box = ref::bounds(object);
  if (box.empty()) return fail("the object is empty (its bounds are empty)");
  if (!box.bounded()) return fail("the object is unbounded: no level-set mesh");
  const Vec3d ext = box.hi - box.lo;
  const double h = voxel > 0 ? voxel : ext.maxCoeff() / kVoxelsPerExtent;
  if (!(h > 0)) return fail("the object has no extent");
  if (ext.maxCoeff() / h > 4096) return fail("more than 4096 voxels along an axis: give a larger voxel");
  const double L = std::max(1.0, ref::lipschitz(object));
  // volumeToMesh reads the 8 voxel values at the corners of each cell the surface crosses; such a
  // corner lies within √3 voxels of the surface, so |f| ≤ √3 L h there: the band keeps every one
  // of them (1.8 > √3), and the rest take ±band by the flood fill.
  const double band = 1.8 * L * h;
  constexpr int B = 8;  // OpenVDB's leaf size
  openvdb::Coord lo, hi;
  for (int k = 0; k < 3; ++k) {
    lo[k] = static_cast<int>(std::floor(box.lo[k] / h)) - 3;
    hi[k] = static_cast<int>(std::ceil(box.hi[k] / h)) + 3;
    lo[k] = lo[k] - ((lo[k] % B) + B) % B;  // aligned to blocks
  }
  const int nb[3] = {(hi[0] - lo[0]) / B + 1, (hi[1] - lo[1]) / B + 1, (hi[2] - lo[2]) / B + 1};
  const long long blocks = static_cast<long long>(nb[0]) * nb[1] * nb[2];
  struct Sample {
    openvdb::Coord c;
    float f;
  };
  std::vector<std::vector<Sample>> found(static_cast<std::size_t>(blocks));
  const double r_block = std::sqrt(3.0) * 0.5 * (B - 1) * h;
  tbb::parallel_for(0LL, blocks, [&](long long b) {
    const int bi = static_cast<int>(b % nb[0]), bj = static_cast<int>((b / nb[0]) % nb[1]), bk = static_cast<int>(b / (static_cast<long long>(nb[0]) * nb[1]));
    const openvdb::Coord o(lo[0] + B * bi, lo[1] + B * bj, lo[2] + B * bk);
    const Vec3d centre = h * (Vec3d(o[0], o[1], o[2]) + Vec3d::Constant(0.5 * (B - 1)));
    if (std::abs(ref::distance(object, centre)) > L * r_block + band) return;
    std::vector<Sample>& out = found[static_cast<std::size_t>(b)];
    for (int i = 0; i < B; ++i)
      for (int j = 0; j < B; ++j)
        for (int k = 0; k < B; ++k) {
          const openvdb::Coord c(o[0] + i, o[1] + j, o[2] + k);
          const double f = ref::distance(object, h * Vec3d(c[0], c[1], c[2]));
          if (std::abs(f) < band) out.push_back({c, static_cast<float>(f)});
        }
  });
  auto grid = openvdb::FloatGrid::create(static_cast<float>(band));
  grid->setTransform(openvdb::math::Transform::createLinearTransform(h));
  grid->setGridClass(openvdb::GRID_LEVEL_SET);
  long long band_voxels = 0;
  {
    auto acc = grid->getAccessor();
    for (const auto& v : found) {
      for (const Sample& s : v) acc.setValue(s.c, s.f);
      band_voxels += static_cast<long long>(v.size());
    }
  }
  found.clear();
  openvdb::tools::signedFloodFill(grid->tree());
  std::vector<openvdb::Vec3s> points;
  std::vector<openvdb::Vec3I> tris;
  std::vector<openvdb::Vec4I> quads;
  openvdb::tools::volumeToMesh(*grid, points, tris, quads, 0.0, 0.0, false);
  grid.reset();
  if (points.empty()) return fail("the level-set mesh is empty (the object is thinner than the voxel, " + std::to_string(h) + " m?)");

  Tessellation t;
  Mesh& m = t.mesh;
  m.vertices.resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) m.vertices[i] = Vec3d(points[i].x(), points[i].y(), points[i].z());
  for (const auto& q : tris) m.triangles.push_back({static_cast<int>(q[0]), static_cast<int>(q[1]), static_cast<int>(q[2])});
  for (const auto& q : quads) {
    m.triangles.push_back({static_cast<int>(q[0]), static_cast<int>(q[1]), static_cast<int>(q[2])});
    m.triangles.push_back({static_cast<int>(q[0]), static_cast<int>(q[2]), static_cast<int>(q[3])});
  }
  // Project each vertex onto f = 0 (Newton along the gradient), at most 2 voxels away.
  std::vector<Vec3d> grad(m.vertices.size());
  std::vector<char> moved(m.vertices.size(), 0);
  std::vector<double> residual(m.vertices.size(), 0.0);
  std::vector<Vec3d> colour(m.vertices.size());
  const double tol = 1e-7 * h;
  tbb::parallel_for(std::size_t{0}, m.vertices.size(), [&](std::size_t i) {
    const Vec3d p0 = m.vertices[i];
    Vec3d p = p0;
    for (int it = 0; it < 40; ++it) {
      const ref::SdfSample s = ref::evaluate_with_gradient(object, p);
      const double g2 = s.gradient.squaredNorm();
      grad[i] = s.gradient;
      residual[i] = std::abs(s.distance);
      if (residual[i] <= tol) {
        moved[i] = 1;
        break;
      }
      if (!(g2 > 0)) break;
      p -= (s.distance / g2) * s.gradient;
      if ((p - p0).norm() > 2 * h) break;
    }
    if (moved[i]) {
      m.vertices[i] = p;
    } else {
      const ref::SdfSample s = ref::evaluate_with_gradient(object, p0);
      grad[i] = s.gradient;
      residual[i] = std::abs(s.distance);
    }
    colour[i] = ref::evaluate(object, m.vertices[i]).color;
  });
  if (m.signed_volume() < 0)
    for (auto& tri : m.triangles) std::swap(tri[1], tri[2]);
  LevelSetStats st;
  st.voxel = h;
  st.band_voxels = band_voxels;
  st.vertices = static_cast<long long>(m.vertices.size());
  st.triangles = static_cast<long long>(m.triangles.size());
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    if (moved[i]) st.max_residual = std::max(st.max_residual, residual[i]);
    else ++st.unprojected;
  }
  double bound = 0;
  for (const auto& tri : m.triangles) {
    double l = 0, theta = 0;
    for (int a = 0; a < 3; ++a) {
      const auto i = static_cast<std::size_t>(tri[static_cast<std::size_t>(a)]);
      const auto j = static_cast<std::size_t>(tri[static_cast<std::size_t>((a + 1) % 3)]);
      l = std::max(l, (m.vertices[i] - m.vertices[j]).norm());
      theta = std::max(theta, std::atan2(grad[i].cross(grad[j]).norm(), grad[i].dot(grad[j])));
    }
    st.max_edge = std::max(st.max_edge, l);
    bound = std::max(bound, theta < 3.0 ? std::min(l, 0.5 * l * std::tan(0.5 * theta)) : l);  // see level_set.h
  }
  t.hausdorff_bound = bound;
  // One colour at every vertex (a material on the object or on all its parts): the object's.
  if (std::all_of(colour.begin(), colour.end(), [&](const Vec3d& c) { return c == colour[0]; })) t.color = colour[0];
  std::ostringstream d;
  d << version() << " volumeToMesh of the reference SDF sampled on a " << h << " m grid (" << band_voxels
    << " band voxels), vertices projected to |f| <= " << st.max_residual << " m (" << st.unprojected
    << " not projected); largest edge " << st.max_edge << " m; min(l, l/2 tan(theta/2)) <= " << bound << " m";
  t.derivation = d.str();
  if (stats) *stats = st;
  return t;
}

}  // namespace softmarch::vdb
