// softmarch simulate: step a scene's soft bodies, write the per-frame diagnostics and the final state.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "apps/commands.h"
#include "conformance/conformance.h"
#include "core/error.h"
#include "core/io/formats.h"
#include "core/scene.h"
#include "core/xpbd.h"
#include "reference/xpbd/body_contact.h"

namespace softmarch::app {

namespace {
const char* kHelp = R"(usage: softmarch simulate SCENE --frames N --out DIR [--impl NAME] [--vtk] [--vtk-every K]

Steps the XPBD soft bodies of the scene (its "bodies" and "physics" keys, and its "sdf" world as a
collider) for N frames of physics.dt each, and writes
  DIR/diagnostics.csv   a header, then one row per frame (frame 0 is the initial state): time,
                        kinetic, potential (gravity), elastic and total energy, volume_ratio (all
                        tets, current over rest), max_abs_volume_error (max over tets |V-V0|/V0),
                        max_edge_strain, inverted_tets, contacts, max_ground_penetration,
                        body_penetrations and max_body_penetration (with physics.body_contacts:
                        boundary vertices of a body inside another, the deepest one's depth),
                        edge_penetrations and max_edge_penetration (boundary edges through
                        another body with neither end inside, the deepest point's depth),
                        non_finite, momentum x y z, solver_trouble
  DIR/final.node        positions after the last frame, bodies in scene order, vertices in input
                        order (with final.ele and final.face: the tets and surfaces, global indices)
  DIR/surface_NNNNN.vtk and DIR/surface.vtk.series   with --vtk: the bodies' surfaces every K frames
                        (ParaView opens the .series file as a time series)

  --frames N      frames to simulate, N >= 1 (required)
  --out DIR       output folder, created when missing (required)
  --impl NAME     the simulate backend: reference (double, Gauss-Seidel or the direct solve),
                  optimized (float, coloured, SIMD, threads) or bullet (Bullet's btSoftBody as a
                  peer, its parameters mapped approximately: docs/xpbd.md); default reference
  --vtk           write the surface series
  --vtk-every K   every K-th frame only (default 1)

A Neo-Hookean body too stiff for the substep (its stiffness number, docs/xpbd.md, above the
largest measured stable) is warned about on stderr under the Gauss-Seidel sweeps, with the
substeps it needs (the direct solve, "physics": {"solver": "direct"}, is stable there).
A frame with a NaN or infinite position, or whose energies, volumes or strains overflow a double
while every particle is finite, stops the run: the diagnostics up to that frame are written, the
frame is named on stderr, and the exit code is 1.
exit codes: 0 success, 1 numerical failure, 2 bad input or usage (nothing is written then).
)";

Mesh surfaces(const SoftBodyWorld& w, const std::vector<Vec3d>& x) {
  Mesh m;
  m.vertices = x;
  for (const auto& b : w.bodies) m.triangles.insert(m.triangles.end(), b.surface.begin(), b.surface.end());
  return m;
}
}  // namespace

const SimulateBackend& simulate_backend(const std::string& impl) {
  conform::register_all_backends();
  if (const SimulateBackend* b = Registry::instance().find_simulate(impl)) {
    if (const std::string why = b->unavailable_reason(); !why.empty())
      throw UsageError("--impl " + impl + ": unavailable here: " + why);
    return *b;
  }
  std::string names;
  for (const auto& b : Registry::instance().simulate()) names += (names.empty() ? "" : ", ") + b->name();
  throw UsageError("--impl: unknown simulate backend '" + impl + "' (this build has: " + names + ")");
}

int cmd_simulate(const std::vector<std::string>& args) {
  std::string scene_path, out_dir, impl = "reference";
  int frames = 0, vtk_every = 1;
  bool vtk = false;
  ArgList a(args, "simulate");
  while (a.next()) {
    if (a.is("--help") || a.is("-h")) {
      std::cout << kHelp;
      return 0;
    } else if (a.is("--frames")) {
      frames = a.int_value(1, 100000000);
    } else if (a.is("--out")) {
      out_dir = a.value();
    } else if (a.is("--impl")) {
      impl = a.value();
    } else if (a.is("--vtk")) {
      vtk = true;
    } else if (a.is("--vtk-every")) {
      vtk_every = a.int_value(1, 100000000);
    } else if (!a.positional()) {
      a.unknown();
    } else if (scene_path.empty()) {
      scene_path = a.arg();
    } else {
      throw UsageError("simulate: one scene only (got '" + scene_path + "' and '" + a.arg() + "')");
    }
  }
  if (scene_path.empty()) throw UsageError("simulate: a SCENE is required (see softmarch simulate --help)");
  if (frames == 0) throw UsageError("simulate: --frames N is required");
  if (out_dir.empty()) throw UsageError("simulate: --out DIR is required");
  const SimulateBackend& backend = simulate_backend(impl);

  const Scene scene = load_scene(scene_path);
  if (scene.bodies.empty()) throw InputError(scene_path, 0, "/bodies", "the scene has no soft bodies to simulate");
  const SoftBodyWorld world = build_world(scene);
  // Known numerical trouble, reported before it happens: a Neo-Hookean body too stiff for the
  // substep gains energy under the sweeps instead of losing it (core/xpbd.h, neo_hookean_stiffness;
  // the direct solve's geometric stiffness holds it, reference/xpbd/direct.cpp).
  const NeoHookeanStiffness stiff = neo_hookean_stiffness(world);
  if (stiff.number > kNeoHookeanStableStiffness && world.physics.solver == Physics::Solver::GaussSeidel) {
    // In double: for a young_modulus of 1e308 Pa the count is 1e152, which as an int printed
    // "substeps >= -2147483648". Above the scene format's limit of 100000 the advice is the other two.
    const double needed = std::ceil(world.physics.substeps * std::sqrt(stiff.number / kNeoHookeanStableStiffness));
    char advice[96];
    if (needed <= Physics::kMaxSubsteps)
      std::snprintf(advice, sizeof advice, "use physics.substeps >= %.0f (now %d), ", needed, world.physics.substeps);
    else
      std::snprintf(advice, sizeof advice, "it would need %.3g substeps (the scene format takes up to %d), so use ", needed, Physics::kMaxSubsteps);
    std::fprintf(stderr,
                 "simulate: warning: /bodies/%d: Neo-Hookean stiffness number (omega h)^2 = %.3g at tet %d, above %.3g, "
                 "the largest measured stable; one sweep per substep may gain energy: %sa smaller young_modulus, or "
                 "physics.solver \"direct\" (reference backend)\n",
                 stiff.body, stiff.number, stiff.tet, kNeoHookeanStableStiffness, advice);
  }
  for (std::size_t b = 0; b < world.bodies.size(); ++b) {
    const SoftBodyRange& r = world.bodies[b];
    if (r.overlapping_pairs == 0) continue;
    std::fprintf(stderr,
                 "simulate: warning: /bodies/%zu/mesh: %d pairs of tets lie on the same side of a face they share, so they "
                 "overlap (the first: tets %d and %d at face (%d, %d, %d)); their common volume's mass is counted twice\n",
                 b, r.overlapping_pairs, r.first_overlap[0], r.first_overlap[1], r.first_overlap_face[0], r.first_overlap_face[1],
                 r.first_overlap_face[2]);
  }
  // The initial state's energies must be doubles, or no frame's diagnostics are (found by hand: an
  // initial velocity of 1e300 m/s, and gravity of 1e308 m/s², each wrote inf at frame 0 and ran to
  // exit code 0). Bad input: refused before anything is written, naming the body.
  {
    SimState s0;
    s0.x = world.x;
    s0.v = world.v;
    const FrameDiagnostics d0 = diagnose(world, s0, 0, 0);
    if (!std::isfinite(d0.kinetic_energy) || !std::isfinite(d0.potential_energy) || !std::isfinite(d0.elastic_energy)) {
      const Vec3d& g = world.physics.gravity;
      for (std::size_t b = 0; b < world.bodies.size(); ++b) {
        const SoftBodyRange& r = world.bodies[b];
        double ke = 0, pe = 0, fastest = 0, heaviest = 0, farthest = 0;
        for (int i = r.vertex_begin; i < r.vertex_end; ++i) {
          const auto u = static_cast<std::size_t>(i);
          if (world.inv_mass[u] == 0) continue;
          const double m = 1.0 / world.inv_mass[u];
          ke += 0.5 * m * world.v[u].squaredNorm();
          pe -= m * g.dot(world.x[u]);
          fastest = std::max(fastest, world.v[u].stableNorm());
          heaviest = std::max(heaviest, m);
          farthest = std::max(farthest, world.x[u].cwiseAbs().maxCoeff());
        }
        char buf[300];
        const std::string at = "/bodies/" + std::to_string(b);
        if (!std::isfinite(ke)) {
          std::snprintf(buf, sizeof buf,
                        "the body's initial kinetic energy overflows a double (particles of up to %.3g kg at up to %.3g m/s), "
                        "so would every frame's diagnostics",
                        heaviest, fastest);
          throw InputError(scene_path, 0, at + "/velocity", buf);
        }
        if (!std::isfinite(pe)) {
          std::snprintf(buf, sizeof buf,
                        "the body's initial potential energy overflows a double (particles of up to %.3g kg up to %.3g m from "
                        "the origin, gravity %.3g m/s^2), so would every frame's diagnostics",
                        heaviest, farthest, g.stableNorm());
          throw InputError(scene_path, 0, at, buf);
        }
      }
      throw InputError(scene_path, 0, "/bodies", "the bodies' initial energies overflow a double together, so would every frame's diagnostics");
    }
  }
  std::string why;
  std::unique_ptr<Simulation> sim = backend.create(world, &why);
  if (!sim) throw UsageError("--impl " + impl + " cannot simulate this scene: " + why);
  for (const std::string& c : backend.caveats(world)) std::fprintf(stderr, "simulate: warning: %s\n", c.c_str());

  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw InputError(out_dir, 0, "cannot create the output folder: " + ec.message());

  const bool progress = isatty(STDERR_FILENO) != 0;
  std::string csv = diagnostics_csv_header();
  std::ostringstream series;
  series << "{\n  \"file-series-version\": \"1.0\",\n  \"files\": [\n";
  bool first_vtk = true;
  auto write_frame_vtk = [&](int f, const SimState& s) {
    char name[64];
    std::snprintf(name, sizeof name, "surface_%05d.vtk", f);
    io::write_vtk((fs::path(out_dir) / name).string(), surfaces(world, s.x));
    series << (first_vtk ? "" : ",\n") << "    {\"name\": \"" << name << "\", \"time\": " << f * world.physics.dt << "}";
    first_vtk = false;
  };
  // Body against body: what each frame leaves inside (the contact pass's residue, or a body
  // pushed through another), measured the same way for every backend.
  std::unique_ptr<ref::BodyContacts> body_contacts;
  if (world.physics.body_contacts) body_contacts = std::make_unique<ref::BodyContacts>(world);
  int deepest_frame = 0, deepest_body = -1, deepest_other = -1;
  double deepest = 0;
  auto diagnose_frame = [&](const SimState& st, int f) {
    FrameDiagnostics fd = diagnose(world, st, f, f * world.physics.dt);
    if (body_contacts && fd.non_finite == 0) {
      const ref::BodyContacts::Overlap o = body_contacts->overlap(st.x.data());
      fd.body_penetrations = o.vertices;
      fd.max_body_penetration = o.max_depth;
      fd.edge_penetrations = o.edges;
      fd.max_edge_penetration = o.max_edge_depth;
      if (o.max_depth > deepest) {
        deepest = o.max_depth;
        deepest_frame = f;
        deepest_body = o.body;
        deepest_other = o.other;
      }
    }
    return fd;
  };
  SimState s = sim->state();
  FrameDiagnostics d = diagnose_frame(s, 0);
  csv += diagnostics_csv_row(d);
  if (vtk) write_frame_vtk(0, s);
  FrameDiagnostics worst = d;
  int failed_frame = -1;
  std::string overflowed;  // the diagnostics that overflowed at failed_frame (empty: a non-finite particle)
  int trouble_frames = 0, first_trouble = 0;
  std::string trouble;
  const auto t0 = std::chrono::steady_clock::now();
  double stepping = 0;  // of it in step_frame (the rest: state, diagnostics, CSV, VTK)
  for (int f = 1; f <= frames; ++f) {
    const auto s0 = std::chrono::steady_clock::now();
    sim->step_frame();
    stepping += std::chrono::duration<double>(std::chrono::steady_clock::now() - s0).count();
    s = sim->state();
    d = diagnose_frame(s, f);
    if (std::string t = sim->trouble(); !t.empty()) {
      d.solver_trouble = 1;
      if (trouble_frames++ == 0) {
        first_trouble = f;
        trouble = std::move(t);
      }
    }
    csv += diagnostics_csv_row(d);
    worst.max_abs_volume_error = std::max(worst.max_abs_volume_error, d.max_abs_volume_error);
    worst.max_edge_strain = std::max(worst.max_edge_strain, d.max_edge_strain);
    worst.inverted_tets = std::max(worst.inverted_tets, d.inverted_tets);
    worst.contacts = std::max(worst.contacts, d.contacts);
    worst.max_attachment_gap = std::max(worst.max_attachment_gap, d.max_attachment_gap);
    if (vtk && f % vtk_every == 0) write_frame_vtk(f, s);
    if (progress && (f % 10 == 0 || f == frames)) std::fprintf(stderr, "\rframe %d/%d", f, frames);
    if (d.non_finite > 0) {
      failed_frame = f;
      break;
    }
    // Finite particles whose energies or volumes overflow a double (gravity of 1e300 m/s² gave
    // kinetic energy inf and total energy NaN with exit code 0): as numerical a failure.
    overflowed.clear();
    for (const auto& [name, v] : {std::pair<const char*, double>{"kinetic_energy", d.kinetic_energy},
                                  {"potential_energy", d.potential_energy},
                                  {"elastic_energy", d.elastic_energy},
                                  {"volume_ratio", d.volume_ratio},
                                  {"max_abs_volume_error", d.max_abs_volume_error},
                                  {"max_edge_strain", d.max_edge_strain}})
      if (!std::isfinite(v)) overflowed += std::string(overflowed.empty() ? "" : ", ") + name;
    if (!overflowed.empty()) {
      failed_frame = f;
      break;
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (progress) std::fprintf(stderr, "\n");
  io::write_file_atomic((fs::path(out_dir) / "diagnostics.csv").string(), csv);
  if (vtk) {
    series << "\n  ]\n}\n";
    io::write_file_atomic((fs::path(out_dir) / "surface.vtk.series").string(), series.str());
  }
  TetMesh final_mesh;
  final_mesh.vertices = s.x;
  final_mesh.tets = world.tets;
  for (const auto& b : world.bodies) final_mesh.faces.insert(final_mesh.faces.end(), b.surface.begin(), b.surface.end());
  if (failed_frame < 0) io::write_tetgen((fs::path(out_dir) / "final").string(), final_mesh);

  const int done = failed_frame < 0 ? frames : failed_frame;
  const auto pinned = std::count(world.inv_mass.begin(), world.inv_mass.end(), 0.0);
  std::size_t moving = 0;
  for (const PinMotion& m : world.pin_motions) moving += m.particles.size();
  const std::string pinned_note =
      pinned > 0 ? " (" + std::to_string(pinned) + " pinned" + (moving > 0 ? ", " + std::to_string(moving) + " of them moving" : "") + ")" : "";
  std::printf("simulate: %zu bodies, %zu particles%s, %zu edges, %zu tets; %d frames x %d substeps x %d iterations, "
              "backend %s\n",
              world.bodies.size(), world.x.size(), pinned_note.c_str(), world.edges.size(), world.tets.size(), done,
              world.physics.substeps, world.physics.iterations, impl.c_str());
  std::printf("  time %.3f s (%.3f ms per frame; stepping %.3f ms, the diagnostics and output the rest)\n", seconds,
              1e3 * seconds / done, 1e3 * stepping / done);
  std::printf("  last frame: volume ratio %.6f, kinetic energy %.6g J, contacts %d, inverted tets %d\n", d.volume_ratio,
              d.kinetic_energy, d.contacts, d.inverted_tets);
  std::printf("  worst over the run: |V-V0|/V0 %.3g, edge strain %.3g, inverted tets %d\n", worst.max_abs_volume_error,
              worst.max_edge_strain, worst.inverted_tets);
  if (!world.attachments.empty())
    std::printf("  attachments: %zu, the widest gap over the run %.3g m\n", world.attachments.size(), worst.max_attachment_gap);
  if (body_contacts) {
    if (deepest > 0)
      std::printf("  deepest body penetration %.3g m, at frame %d (a vertex of /bodies/%d inside /bodies/%d)\n", deepest,
                  deepest_frame, deepest_body, deepest_other);
    else
      std::printf("  deepest body penetration 0 m (no vertex of a body inside another at the end of any frame)\n");
  }
  std::printf("  wrote %s/diagnostics.csv%s\n", out_dir.c_str(), failed_frame < 0 ? ", final.node, final.ele, final.face" : "");
  if (trouble_frames > 0)
    std::fprintf(stderr, "simulate: warning: numerical trouble in %d frames, the first at frame %d: %s\n", trouble_frames,
                 first_trouble, trouble.c_str());
  if (failed_frame >= 0 && d.non_finite > 0) {
    std::fprintf(stderr, "simulate: numerical failure: %d particles have non-finite positions or velocities at frame %d "
                         "(t = %g s); the diagnostics up to that frame are written, final.node is not\n",
                 d.non_finite, failed_frame, failed_frame * world.physics.dt);
    return 1;
  }
  if (failed_frame >= 0) {
    double fastest = 0, farthest = 0;
    for (const Vec3d& v : s.v) fastest = std::max(fastest, v.stableNorm());  // |v|² may overflow
    for (const Vec3d& x : s.x) farthest = std::max(farthest, x.cwiseAbs().maxCoeff());
    const bool one = overflowed.find(',') == std::string::npos;
    std::fprintf(stderr, "simulate: numerical failure: the particles are finite but %s overflow%s a double at frame %d (t = %g s): "
                         "the fastest moves at %.3g m/s, the farthest is %.3g m from the origin; the diagnostics up to that "
                         "frame are written, final.node is not\n",
                 overflowed.c_str(), one ? "s" : "", failed_frame, failed_frame * world.physics.dt, fastest, farthest);
    return 1;
  }
  return 0;
}

}  // namespace softmarch::app
