#include "core/backend.h"

namespace softmarch {

const char* to_string(Capability c) {
  switch (c) {
    case Capability::Sdf: return "sdf";
    case Capability::Delaunay: return "delaunay";
    case Capability::Tetra: return "tetra";
    case Capability::Simulate: return "simulate";
    case Capability::Render: return "render";
  }
  return "?";
}

const char* to_string(BackendRole r) {
  switch (r) {
    case BackendRole::Reference: return "reference";
    case BackendRole::Optimized: return "optimized";
    case BackendRole::Gpu: return "gpu";
    case BackendRole::Oracle: return "oracle";
  }
  return "?";
}

const char* to_string(Exactness e) {
  switch (e) {
    case Exactness::Exact: return "exact";
    case Exactness::Bound: return "bound";
    case Exactness::None: return "none";
  }
  return "?";
}

namespace {
class FunctionDelaunay final : public DelaunayBackend {
 public:
  FunctionDelaunay(std::string name, BackendRole role, std::string description, DelaunayFunction fn)
      : name_(std::move(name)), role_(role), description_(std::move(description)), fn_(std::move(fn)) {}
  std::string name() const override { return name_; }
  BackendRole role() const override { return role_; }
  std::string description() const override { return description_; }
  DelaunayResult triangulate(std::span<const Vec3d> points, const DelaunayOptions& opts) const override {
    return fn_(points, opts);
  }

 private:
  std::string name_;
  BackendRole role_;
  std::string description_;
  DelaunayFunction fn_;
};
}  // namespace

std::unique_ptr<DelaunayBackend> make_delaunay_backend(std::string name, BackendRole role, std::string description,
                                                       DelaunayFunction fn) {
  return std::make_unique<FunctionDelaunay>(std::move(name), role, std::move(description), std::move(fn));
}

Registry& Registry::instance() {
  static Registry r;
  return r;
}

void Registry::add(std::unique_ptr<SdfBackend> b) {
  for (const auto& e : sdf_)
    if (e->name() == b->name()) return;  // registering twice is harmless
  sdf_.push_back(std::move(b));
}

const SdfBackend* Registry::find_sdf(const std::string& name) const {
  for (const auto& e : sdf_)
    if (e->name() == name) return e.get();
  return nullptr;
}

void Registry::add(std::unique_ptr<DelaunayBackend> b) {
  for (const auto& e : delaunay_)
    if (e->name() == b->name()) return;
  delaunay_.push_back(std::move(b));
}

const DelaunayBackend* Registry::find_delaunay(const std::string& name) const {
  for (const auto& e : delaunay_)
    if (e->name() == name) return e.get();
  return nullptr;
}

void Registry::add(std::unique_ptr<SimulateBackend> b) {
  for (const auto& e : simulate_)
    if (e->name() == b->name()) return;
  simulate_.push_back(std::move(b));
}

const SimulateBackend* Registry::find_simulate(const std::string& name) const {
  for (const auto& e : simulate_)
    if (e->name() == name) return e.get();
  return nullptr;
}

void Registry::add(std::unique_ptr<RenderBackend> b) {
  for (const auto& e : render_)
    if (e->name() == b->name()) return;
  render_.push_back(std::move(b));
}

const RenderBackend* Registry::find_render(const std::string& name) const {
  for (const auto& e : render_)
    if (e->name() == name) return e.get();
  return nullptr;
}

std::vector<Registry::Row> Registry::table() const {
  std::vector<Row> rows;
  for (const auto& b : sdf_) rows.push_back({Capability::Sdf, b->name(), b->role(), b->description(), b->unavailable_reason()});
  for (const auto& b : delaunay_)
    rows.push_back({Capability::Delaunay, b->name(), b->role(), b->description(), b->unavailable_reason()});
  for (const auto& b : simulate_)
    rows.push_back({Capability::Simulate, b->name(), b->role(), b->description(), b->unavailable_reason()});
  for (const auto& b : render_)
    rows.push_back({Capability::Render, b->name(), b->role(), b->description(), b->unavailable_reason()});
  return rows;
}

}  // namespace softmarch
