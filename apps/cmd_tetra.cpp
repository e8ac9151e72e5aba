// softmarch tetra: a closed surface mesh to a tet mesh (TetGen .node/.ele/.face and VTK).
#include <chrono>
#include <cstdio>
#include <iostream>

#include "apps/commands.h"
#include "conformance/conformance.h"
#include "core/error.h"
#include "core/io/formats.h"
#include "oracles/cgal/cgal.h"
#include "reference/tetra/tetra.h"

namespace softmarch::app {

namespace {
const char* kHelp = R"(usage: softmarch tetra SURFACE -o OUT [--impl NAME] [--interior-resolution N] [--min-quality Q]
                       [--fill-holes N] [--repair-self-intersections] [--surface-vertices N]
                       [--surface-out FILE.off]

Tetrahedralizes the closed surface in SURFACE (OFF, OBJ, PLY or STL): its vertices plus the inside
centres of a grid with N cells along the longest side, Delaunay (by backend NAME), the tets whose
centroid is outside removed (3-ray vote, generalized winding number on ties), boundary slivers with
radius ratio < Q peeled. Writes OUT.node, OUT.ele, OUT.face (TetGen, 0-based) and OUT.vtk, and
prints the quality summary. The surface must be closed, manifold, consistently oriented and free of
self-intersections (checked, CGAL for the last); duplicate vertices are merged, unused ones dropped
and an inward orientation flipped, and the summary says so.

  -o OUT                     output base name (required; an extension is dropped)
  --impl NAME                the delaunay backend: reference | optimized | cgal | cgal-parallel
                             (default optimized)
  --interior-resolution N    grid cells along the longest side, 0 for none (default 10)
  --min-quality Q            radius ratio below which boundary tets are peeled, in [0, 1) (default 0.05)
  --fill-holes N             close holes of up to N edges with fans of triangles (default 0: refuse
                             a surface with holes); the summary lists the holes filled
  --repair-self-intersections
                             remove self-intersections with CGAL's experimental
                             remove_self_intersections (patches smoothed or refilled) instead of
                             refusing the surface; the summary says how many pairs were removed
  --surface-out FILE.off     also write the surface that was meshed (after the repairs), e.g. to
                             give another mesher the same input
  --surface-vertices N       first simplify the surface to about N vertices (CGAL edge collapse,
                             Lindstrom-Turk), e.g. to make a coarse simulation mesh; N >= 4

exit codes: 0 success, 2 bad input or usage (nothing is written then).
)";
}  // namespace

int cmd_tetra(const std::vector<std::string>& args) {
  std::string input, output, impl = "optimized", surface_out;
  ref::TetraOptions opts;
  int fill_holes = 0, surface_vertices = 0;
  bool repair_crossings = false;
  ArgList a(args, "tetra");
  while (a.next()) {
    if (a.is("--help") || a.is("-h")) {
      std::cout << kHelp;
      return 0;
    } else if (a.is("-o")) {
      output = a.value();
    } else if (a.is("--impl")) {
      impl = a.value();
    } else if (a.is("--interior-resolution")) {
      opts.interior_resolution = a.int_value(0, 400);
    } else if (a.is("--fill-holes")) {
      fill_holes = a.int_value(0, 1000);
    } else if (a.is("--surface-out")) {
      surface_out = a.value();
    } else if (a.is("--repair-self-intersections")) {
      repair_crossings = true;
    } else if (a.is("--surface-vertices")) {
      surface_vertices = a.int_value(4, 100000000);
    } else if (a.is("--min-quality")) {
      opts.min_quality = a.double_value(0, 0.999);
    } else if (!a.positional()) {
      a.unknown();
    } else if (input.empty()) {
      input = a.arg();
    } else {
      throw UsageError("tetra: one input file expected, got '" + input + "' and '" + a.arg() + "'");
    }
  }
  if (input.empty()) throw UsageError("tetra: SURFACE is required (see softmarch tetra --help)");
  if (output.empty()) throw UsageError("tetra: -o OUT is required");
  const DelaunayBackend* backend = &delaunay_backend(impl);
  const Mesh raw = io::read_surface(input);
  ref::TetraReport report;
  Mesh surface = ref::prepare_surface(raw, input, &report.repairs, fill_holes);
  if (surface_vertices > 0 && static_cast<int>(surface.vertices.size()) > surface_vertices) {
    const std::size_t before = surface.vertices.size();
    try {
      surface = cgal::simplify_surface(surface, surface_vertices);
    } catch (const std::invalid_argument& e) {
      throw InputError(input, 0, std::string("cannot simplify: ") + e.what());
    }
    report.repairs.push_back("simplified from " + std::to_string(before) + " to " + std::to_string(surface.vertices.size()) +
                             " vertices (CGAL edge collapse, Lindstrom-Turk)");
  }
  std::pair<int, int> pair{-1, -1};
  std::size_t crossings = 0;
  try {
    crossings = cgal::self_intersections(surface, &pair);
    if (crossings > 0 && repair_crossings) {
      const std::size_t before = crossings, triangles = surface.triangles.size();
      surface = cgal::remove_self_intersections(surface);
      crossings = cgal::self_intersections(surface, &pair);
      if (crossings == 0) {
        // The patches may have left unused vertices or joined sheets: check and tidy again.
        std::vector<std::string> more;
        surface = ref::prepare_surface(surface, input, &more, 0);
        report.repairs.push_back("self-intersections: " + std::to_string(before) +
                                 " pairs of triangles removed (CGAL experimental remove_self_intersections; " +
                                 std::to_string(triangles) + " -> " + std::to_string(surface.triangles.size()) + " triangles)");
        report.repairs.insert(report.repairs.end(), more.begin(), more.end());
      }
    }
  } catch (const std::invalid_argument& e) {
    throw InputError(input, 0, e.what());
  }
  if (crossings > 0)
    throw InputError(input, 0, "the surface intersects itself: " + std::to_string(crossings) + " pairs of triangles, first " +
                                   std::to_string(pair.first) + " and " + std::to_string(pair.second) +
                                   (repair_crossings ? " (left after --repair-self-intersections)"
                                                     : " (numbered after merging duplicate vertices; --repair-self-intersections may remove them)"));
  const auto t0 = std::chrono::steady_clock::now();
  const TetMesh mesh = ref::tetrahedralize(surface, opts, *backend, &report);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << report.summary();
  std::printf("time: %.3f s (delaunay: %s)\n", seconds, impl.c_str());
  io::write_tetgen(output, mesh);
  std::string base = output;
  if (const auto dot = base.find_last_of('.'); dot != std::string::npos && base.find('/', dot) == std::string::npos)
    base = base.substr(0, dot);
  io::write_vtk(base + ".vtk", mesh);
  if (!surface_out.empty()) {
    io::write_off(surface_out, surface);
    std::printf("wrote %s (the surface meshed)\n", surface_out.c_str());
  }
  std::printf("wrote %s.node, %s.ele, %s.face, %s.vtk\n", base.c_str(), base.c_str(), base.c_str(), base.c_str());
  return 0;
}

}  // namespace softmarch::app
