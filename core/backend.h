// softmarch/core/backend.h — one interface per capability, and the registry of backends.
//
// Each capability is one abstract interface that every backend implements: the reference, the
// optimized twins, CUDA when a GPU is present, and the oracles built on trusted libraries. The
// conformance runner and the tests iterate over the registry, so a backend is tested by every case
// the moment it registers. A backend that cannot run here (no GPU, library built without) still
// registers and says why it is unavailable, so the run reports a SKIP instead of a silent pass.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/delaunay.h"
#include "core/math.h"
#include "core/render.h"
#include "core/sdf_node.h"
#include "core/xpbd.h"

namespace softmarch {

enum class Capability { Sdf, Delaunay, Tetra, Simulate, Render };
const char* to_string(Capability c);

enum class BackendRole { Reference, Optimized, Gpu, Oracle };
const char* to_string(BackendRole r);

// How an SDF value relates to the true signed distance to its own zero set.
enum class Exactness {
  Exact,  // equals the signed Euclidean distance
  Bound,  // |f| ≤ the distance, with the right sign (1-Lipschitz): sphere tracing steps by f
  None,   // neither; only the Lipschitz bound L holds: sphere tracing steps by f / L
};
const char* to_string(Exactness e);

// What a backend says about the field it evaluates.
struct SdfFieldInfo {
  Exactness exactness = Exactness::None;
  double lipschitz = 1.0;  // |f(a) − f(b)| ≤ L |a − b| for all a, b
  Aabb bounds;             // contains the solid {f ≤ 0}
  // A backend that approximates the true shape (a tessellation) states how far its surface may
  // lie from the true one (Hausdorff distance); 0 for backends that evaluate the formula itself.
  double surface_error = 0.0;
};

// An SDF compiled by one backend for one tree. Evaluation is const and thread-safe.
class SdfField {
 public:
  virtual ~SdfField() = default;
  // Signed distances at `points` into `out` (same length). Negative inside.
  virtual void distance(std::span<const Vec3d> points, std::span<double> out) const = 0;
  virtual SdfFieldInfo info() const = 0;
};

class SdfBackend {
 public:
  virtual ~SdfBackend() = default;
  virtual std::string name() const = 0;
  virtual BackendRole role() const = 0;
  virtual std::string description() const = 0;
  // Empty when this backend can run on this machine; otherwise why not (reported as SKIP).
  virtual std::string unavailable_reason() const { return {}; }
  // Compiles the tree; returns nullptr and sets *why when this backend does not support it.
  virtual std::unique_ptr<SdfField> compile(const SdfNode& tree, std::string* why) const = 0;
};

// The delaunay capability (core/delaunay.h): triangulate() returns a Delaunay tetrahedralization
// of the distinct input points, or throws InputError for bad coordinates.
class DelaunayBackend {
 public:
  virtual ~DelaunayBackend() = default;
  virtual std::string name() const = 0;
  virtual BackendRole role() const = 0;
  virtual std::string description() const = 0;
  virtual std::string unavailable_reason() const { return {}; }
  virtual DelaunayResult triangulate(std::span<const Vec3d> points, const DelaunayOptions& opts) const = 0;
};

// A delaunay backend that is one function (every backend so far): name, role, description, and
// the function that triangulates.
using DelaunayFunction = std::function<DelaunayResult(std::span<const Vec3d>, const DelaunayOptions&)>;
std::unique_ptr<DelaunayBackend> make_delaunay_backend(std::string name, BackendRole role, std::string description,
                                                       DelaunayFunction fn);

// The simulate capability (core/xpbd.h): create() makes a Simulation of a world.
class SimulateBackend {
 public:
  virtual ~SimulateBackend() = default;
  virtual std::string name() const = 0;
  virtual BackendRole role() const = 0;
  virtual std::string description() const = 0;
  virtual std::string unavailable_reason() const { return {}; }
  // nullptr and *why set when this backend cannot simulate the world (a feature it lacks).
  virtual std::unique_ptr<Simulation> create(const SoftBodyWorld& world, std::string* why) const = 0;
  // What this backend knows it will get wrong on a world it takes (its precision, say), one
  // sentence each: `softmarch simulate` prints them as warnings, the conformance suite adds them
  // to a case's SKIP.
  virtual std::vector<std::string> caveats(const SoftBodyWorld&) const { return {}; }
};

// The render capability (core/render.h): prepare() compiles a scene into a Renderer.
class RenderBackend {
 public:
  virtual ~RenderBackend() = default;
  virtual std::string name() const = 0;
  virtual BackendRole role() const = 0;
  virtual std::string description() const = 0;
  virtual std::string unavailable_reason() const { return {}; }
  // nullptr and *why set when the backend does not support something the scene uses.
  virtual std::unique_ptr<Renderer> prepare(const Scene& scene, std::string* why) const = 0;
};

// The table of capability × backend. Backends register once, explicitly (no static-init tricks
// that a static library's linker would drop); see conformance/register_all.cpp.
class Registry {
 public:
  static Registry& instance();
  void add(std::unique_ptr<SdfBackend> b);
  const std::vector<std::unique_ptr<SdfBackend>>& sdf() const { return sdf_; }
  const SdfBackend* find_sdf(const std::string& name) const;
  void add(std::unique_ptr<DelaunayBackend> b);
  const std::vector<std::unique_ptr<DelaunayBackend>>& delaunay() const { return delaunay_; }
  const DelaunayBackend* find_delaunay(const std::string& name) const;
  void add(std::unique_ptr<SimulateBackend> b);
  const std::vector<std::unique_ptr<SimulateBackend>>& simulate() const { return simulate_; }
  const SimulateBackend* find_simulate(const std::string& name) const;
  void add(std::unique_ptr<RenderBackend> b);
  const std::vector<std::unique_ptr<RenderBackend>>& render() const { return render_; }
  const RenderBackend* find_render(const std::string& name) const;

  struct Row {
    Capability capability;
    std::string backend;
    BackendRole role;
    std::string description;
    std::string unavailable;  // "" when available
  };
  // Every registered backend of every capability (planned capabilities appear as they land).
  std::vector<Row> table() const;

 private:
  std::vector<std::unique_ptr<SdfBackend>> sdf_;
  std::vector<std::unique_ptr<DelaunayBackend>> delaunay_;
  std::vector<std::unique_ptr<SimulateBackend>> simulate_;
  std::vector<std::unique_ptr<RenderBackend>> render_;
};

}  // namespace softmarch
