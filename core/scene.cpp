// Scene JSON → Scene. Schema: docs/scene-format.md. Unknown keys are errors (a misspelt key would
// otherwise silently fall back to a default).
#include "core/scene.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <utility>

#include "core/io/text_reader.h"
#include "core/json_util.h"
#include "core/scene_json.h"

namespace softmarch {
namespace {

using json::Object;
using Json = nlohmann::json;

constexpr int kMaxDepth = 64;  // deeper trees are refused rather than risking the stack

Transform read_transform(const Object& o) {
  Transform t;
  t.translate = o.vec3("translate", Vec3d::Zero());
  t.rotate_deg = o.vec3("rotate_deg", Vec3d::Zero());
  t.scale = o.positive("scale", 1.0);
  return t;
}

SdfNode read_node(const Json& j, const std::string& src, const std::string& ptr, int depth);

void read_children(const Object& o, SdfNode& n, std::size_t min_count, std::size_t max_count, int depth) {
  if (!o.has("children")) o.fail("children", "required array of child nodes is missing");
  const Json& c = o.raw("children");
  if (!c.is_array()) o.fail("children", "expected an array of nodes, got " + json::describe(c));
  if (c.size() < min_count || c.size() > max_count) {
    const std::string want = min_count == max_count ? std::to_string(min_count)
                             : max_count > 1000000 ? "at least " + std::to_string(min_count)
                                                   : std::to_string(min_count) + " to " + std::to_string(max_count);
    o.fail("children", std::string(to_string(n.kind)) + " takes " + want + " children, got " + std::to_string(c.size()));
  }
  for (std::size_t i = 0; i < c.size(); ++i)
    n.children.push_back(read_node(c[i], o.source(), o.child("children") + "/" + std::to_string(i), depth + 1));
}

Vec3d unit_normal(const Object& o) {
  const Vec3d nrm = o.vec3("normal");
  if (nrm.norm() < 1e-12) o.fail("normal", "the normal must not be zero");
  return nrm.normalized();
}

SdfNode read_node(const Json& j, const std::string& src, const std::string& ptr, int depth) {
  const Object o(j, src, ptr);
  if (depth > kMaxDepth) o.fail_here("the SDF tree is deeper than " + std::to_string(kMaxDepth) + " levels");
  SdfNode n;
  n.pointer = ptr;
  n.transform = read_transform(o);
  if (o.has("material")) {
    const Object m(o.raw("material"), src, o.child("material"));
    m.only({"color"});
    n.color = m.color("color", Vec3d(0.8, 0.8, 0.8));
  }
  const bool shape = o.has("shape"), op = o.has("op");
  if (shape == op) o.fail_here("a node needs exactly one of \"shape\" (a primitive) or \"op\" (an operator)");
  const std::string name = shape ? o.string("shape") : o.string("op");
  const char* key = shape ? "shape" : "op";
#define SM_COMMON "shape", "op", "translate", "rotate_deg", "scale", "material"
  if (shape) {
    if (name == "sphere") {
      o.only({SM_COMMON, "radius"});
      n.kind = SdfKind::Sphere;
      n.radius = o.positive("radius");
    } else if (name == "box") {
      o.only({SM_COMMON, "half_extents"});
      n.kind = SdfKind::Box;
      n.half_extents = o.vec3("half_extents");
      if ((n.half_extents.array() <= 0).any()) o.fail("half_extents", "every half extent must be positive");
    } else if (name == "round_box") {
      o.only({SM_COMMON, "half_extents", "radius"});
      n.kind = SdfKind::RoundBox;
      n.half_extents = o.vec3("half_extents");
      if ((n.half_extents.array() <= 0).any()) o.fail("half_extents", "every half extent must be positive");
      n.radius = o.positive("radius");
      if (n.radius > n.half_extents.minCoeff()) o.fail("radius", "the edge radius must not exceed the smallest half extent");
    } else if (name == "plane") {
      o.only({SM_COMMON, "normal", "offset"});
      n.kind = SdfKind::Plane;
      n.normal = unit_normal(o);
      n.offset = o.number("offset", 0.0);
    } else if (name == "torus") {
      o.only({SM_COMMON, "major_radius", "minor_radius"});
      n.kind = SdfKind::Torus;
      n.major_radius = o.positive("major_radius");
      n.minor_radius = o.positive("minor_radius");
      if (n.minor_radius >= n.major_radius) o.fail("minor_radius", "must be smaller than major_radius (a ring torus)");
    } else if (name == "capsule") {
      o.only({SM_COMMON, "a", "b", "radius"});
      n.kind = SdfKind::Capsule;
      n.a = o.vec3("a");
      n.b = o.vec3("b");
      n.radius = o.positive("radius");
    } else if (name == "capped_cylinder") {
      o.only({SM_COMMON, "radius", "half_height"});
      n.kind = SdfKind::CappedCylinder;
      n.radius = o.positive("radius");
      n.half_height = o.positive("half_height");
    } else if (name == "capped_cone") {
      o.only({SM_COMMON, "half_height", "radius_bottom", "radius_top"});
      n.kind = SdfKind::CappedCone;
      n.half_height = o.positive("half_height");
      n.radius_bottom = o.non_negative("radius_bottom", -1);
      n.radius_top = o.non_negative("radius_top", -1);
      if (n.radius_bottom < 0) o.fail("radius_bottom", "required number ≥ 0 is missing");
      if (n.radius_top < 0) o.fail("radius_top", "required number ≥ 0 is missing");
      if (n.radius_bottom + n.radius_top <= 0) o.fail("radius_top", "radius_bottom and radius_top must not both be 0");
    } else if (name == "ellipsoid") {
      o.only({SM_COMMON, "radii"});
      n.kind = SdfKind::Ellipsoid;
      n.radii = o.vec3("radii");
      if ((n.radii.array() <= 0).any()) o.fail("radii", "every radius must be positive");
    } else if (name == "octahedron") {
      o.only({SM_COMMON, "size"});
      n.kind = SdfKind::Octahedron;
      n.size = o.positive("size");
    } else {
      o.fail(key, "unknown shape \"" + name +
                      "\" (expected sphere, box, round_box, plane, torus, capsule, capped_cylinder, capped_cone, "
                      "ellipsoid or octahedron)");
    }
    return n;
  }
  constexpr std::size_t kMany = static_cast<std::size_t>(-1);
  if (name == "union" || name == "intersection") {
    o.only({SM_COMMON, "children"});
    n.kind = name == "union" ? SdfKind::Union : SdfKind::Intersection;
    read_children(o, n, 1, kMany, depth);
  } else if (name == "subtraction") {
    o.only({SM_COMMON, "children"});
    n.kind = SdfKind::Subtraction;
    read_children(o, n, 2, kMany, depth);
  } else if (name == "smooth_union" || name == "smooth_subtraction" || name == "smooth_intersection") {
    o.only({SM_COMMON, "children", "k"});
    n.kind = name == "smooth_union" ? SdfKind::SmoothUnion
             : name == "smooth_subtraction" ? SdfKind::SmoothSubtraction
                                            : SdfKind::SmoothIntersection;
    n.k = o.positive("k");
    read_children(o, n, 2, 2, depth);
  } else if (name == "round") {
    o.only({SM_COMMON, "children", "radius"});
    n.kind = SdfKind::Round;
    n.radius = o.positive("radius");
    read_children(o, n, 1, 1, depth);
  } else if (name == "onion") {
    o.only({SM_COMMON, "children", "thickness"});
    n.kind = SdfKind::Onion;
    n.thickness = o.positive("thickness");
    read_children(o, n, 1, 1, depth);
  } else if (name == "mask") {
    o.only({SM_COMMON, "children"});
    n.kind = SdfKind::Mask;
    read_children(o, n, 2, 2, depth);
  } else if (name == "clip") {
    o.only({SM_COMMON, "children", "normal", "offset"});
    n.kind = SdfKind::Clip;
    n.normal = unit_normal(o);
    n.offset = o.number("offset", 0.0);
    read_children(o, n, 1, 1, depth);
  } else if (name == "displace") {
    o.only({SM_COMMON, "children", "amplitude", "frequency"});
    n.kind = SdfKind::Displace;
    n.amplitude = o.non_negative("amplitude", 0.0);
    n.frequency = o.positive("frequency");
    read_children(o, n, 1, 1, depth);
  } else {
    o.fail(key, "unknown op \"" + name +
                    "\" (expected union, subtraction, intersection, smooth_union, smooth_subtraction, "
                    "smooth_intersection, round, onion, mask, clip or displace)");
  }
#undef SM_COMMON
  return n;
}

Camera read_camera(const Object& o) {
  o.only({"eye", "target", "up", "fov_y_deg", "width", "height"});
  Camera c;
  c.eye = o.vec3("eye", c.eye);
  c.target = o.vec3("target", c.target);
  c.up = o.vec3("up", c.up);
  c.fov_y_deg = o.positive("fov_y_deg", c.fov_y_deg);
  if (c.fov_y_deg >= 180) o.fail("fov_y_deg", "must be below 180 degrees");
  c.width = o.integer("width", c.width, 1, 16384);
  c.height = o.integer("height", c.height, 1, 16384);
  const Vec3d f = c.target - c.eye;
  if (f.norm() < 1e-12) o.fail("target", "eye and target coincide: the view direction is undefined");
  if (f.normalized().cross(c.up).norm() < 1e-9) o.fail("up", "up is zero or parallel to the view direction");
  return c;
}

Light read_light(const Object& o) {
  o.only({"type", "direction", "position", "color", "intensity", "shadow", "softness"});
  Light l;
  const std::string type = o.string("type", "directional");
  if (type == "directional") {
    l.type = Light::Type::Directional;
    l.direction = o.vec3("direction", l.direction);
    if (l.direction.norm() < 1e-12) o.fail("direction", "the direction must not be zero");
    l.direction.normalize();
    if (o.has("position")) o.fail("position", "a directional light has no position");
  } else if (type == "point") {
    l.type = Light::Type::Point;
    l.position = o.vec3("position");
    if (o.has("direction")) o.fail("direction", "a point light has no direction");
  } else {
    o.fail("type", "unknown light type \"" + type + "\" (expected directional or point)");
  }
  l.color = o.color("color", l.color);
  l.intensity = o.non_negative("intensity", l.intensity);
  const std::string shadow = o.string("shadow", "none");
  if (shadow == "none") l.shadow = Light::Shadow::None;
  else if (shadow == "hard") l.shadow = Light::Shadow::Hard;
  else if (shadow == "soft") l.shadow = Light::Shadow::Soft;
  else o.fail("shadow", "unknown shadow \"" + shadow + "\" (expected none, hard or soft)");
  l.softness = o.positive("softness", l.softness);
  return l;
}

RenderSettings read_render(const Object& o) {
  o.only({"max_steps", "hit_epsilon", "max_distance", "ambient_occlusion", "background", "supersample", "ambient",
          "specular", "shininess", "normal_epsilon", "stepping", "relaxation"});
  RenderSettings r;
  r.max_steps = o.integer("max_steps", r.max_steps, 1, 1000000);
  r.hit_epsilon = o.positive("hit_epsilon", r.hit_epsilon);
  r.max_distance = o.positive("max_distance", r.max_distance);
  r.ambient_occlusion = o.boolean("ambient_occlusion", r.ambient_occlusion);
  r.background = o.color("background", r.background);
  r.supersample = o.integer("supersample", r.supersample, 1, 16);
  r.ambient = o.non_negative("ambient", r.ambient);
  r.specular = o.non_negative("specular", r.specular);
  r.shininess = o.integer("shininess", r.shininess, 1, 1024);
  r.normal_epsilon = o.positive("normal_epsilon", r.normal_epsilon);
  const std::string stepping = o.string("stepping", "relaxed");
  if (stepping == "relaxed") r.relaxed = true;
  else if (stepping == "sphere") r.relaxed = false;
  else o.fail("stepping", "unknown stepping \"" + stepping + "\" (expected sphere or relaxed)");
  r.relaxation = o.number("relaxation", r.relaxation);
  if (!(r.relaxation >= 1.0 && r.relaxation < 2.0)) o.fail("relaxation", "expected a number in [1, 2)");
  return r;
}

// A vertex index list of a pin or attach group (the indices' upper bound is the mesh's, checked
// by build_world).
template <class Group>
void read_pin_list(const nlohmann::json& list, const std::string& list_ptr, const std::string& source, Group* g,
                   const char* what = "pinned") {
  g->vertices_pointer = list_ptr;
  std::map<long long, std::size_t> seen;  // index -> its position in the list
  for (std::size_t k = 0; k < list.size(); ++k) {
    const nlohmann::json& v = list[k];
    const std::string at = list_ptr + "/" + std::to_string(k);
    if (!v.is_number_integer()) throw InputError(source, 0, at, "expected a vertex index (an integer >= 0), got " + json::describe(v));
    const long long i = v.get<long long>();
    if (i < 0 || i > std::numeric_limits<int>::max())
      throw InputError(source, 0, at, "expected a vertex index (an integer >= 0), got " + std::to_string(i));
    const auto [it, fresh] = seen.emplace(i, k);
    if (!fresh)
      throw InputError(source, 0, at,
                       "vertex " + std::to_string(i) + " is " + what + " twice (also at " + list_ptr + "/" + std::to_string(it->second) + ")");
    g->vertices.push_back(static_cast<int>(i));
  }
}

// A group's world box {"min", "max"}, min ≤ max on every axis.
std::pair<Vec3d, Vec3d> read_box(const Object& p) {
  const Object box(p.raw("box"), p.source(), p.child("box"));
  box.only({"min", "max"});
  const Vec3d lo = box.vec3("min"), hi = box.vec3("max");
  for (int k = 0; k < 3; ++k)
    if (!(lo[k] <= hi[k])) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "the box's max %.9g is below its min %.9g", hi[k], lo[k]);
      throw InputError(p.source(), 0, box.child("max") + "/" + std::to_string(k), buf);
    }
  return {lo, hi};
}

// One pin group given as an object: "vertices" and/or "box", and its motion.
Body::PinGroup read_pin_group(const Object& p) {
  Body::PinGroup g;
  g.pointer = p.pointer();
  p.only({"vertices", "box", "velocity", "angular_velocity", "centre", "oscillation", "keyframes", "interpolation"});
  if (!p.has("vertices") && !p.has("box")) p.fail_here("give \"vertices\" (mesh vertex indices), \"box\" (a world box), or both");
  if (p.has("vertices")) {
    const nlohmann::json& list = p.raw("vertices");
    if (!list.is_array()) p.fail("vertices", "expected an array of vertex indices, got " + json::describe(list));
    read_pin_list(list, p.child("vertices"), p.source(), &g);
  }
  if (p.has("box")) g.box = read_box(p);
  g.velocity = p.vec3("velocity", Vec3d::Zero());
  g.angular_velocity = p.vec3("angular_velocity", Vec3d::Zero());
  if (p.has("centre")) g.centre = p.vec3("centre");
  if (p.has("oscillation")) {
    const Object o(p.raw("oscillation"), p.source(), p.child("oscillation"));
    o.only({"amplitude", "frequency", "phase_deg"});
    g.amplitude = o.vec3("amplitude");
    g.frequency = o.positive("frequency");  // Hz
    g.phase = o.number("phase_deg", 0.0) * kPi / 180;
  }
  if (p.has("keyframes")) {
    if (p.has("velocity") || p.has("angular_velocity"))
      p.fail(p.has("velocity") ? "velocity" : "angular_velocity",
             "a group moves by \"velocity\" and \"angular_velocity\" or by \"keyframes\", not both");
    const nlohmann::json& list = p.raw("keyframes");
    if (!list.is_array() || list.empty())
      p.fail("keyframes", "expected a non-empty array of keyframes {\"time\", \"translate\", \"rotate_deg\"}, got " + json::describe(list));
    for (std::size_t k = 0; k < list.size(); ++k) {
      const std::string at = p.child("keyframes") + "/" + std::to_string(k);
      if (!list[k].is_object()) throw InputError(p.source(), 0, at, "expected a keyframe object, got " + json::describe(list[k]));
      const Object f(list[k], p.source(), at);
      f.only({"time", "translate", "rotate_deg"});
      PinKeyframe kf;
      kf.time = f.positive("time");  // s
      if (k > 0 && !(kf.time > g.keyframes.back().time)) {
        char buf[200];
        std::snprintf(buf, sizeof buf, "keyframe times must increase: %.9g s after %.9g s at %s/%zu", kf.time, g.keyframes.back().time,
                      p.child("keyframes").c_str(), k - 1);
        f.fail("time", buf);
      }
      kf.translate = f.vec3("translate", Vec3d::Zero());
      kf.rotation = f.vec3("rotate_deg", Vec3d::Zero()) * (kPi / 180);
      g.keyframes.push_back(kf);
    }
  }
  if (p.has("interpolation")) {
    if (!p.has("keyframes")) p.fail("interpolation", "\"interpolation\" says how \"keyframes\" are joined, and the group has none");
    const std::string how = p.string("interpolation");
    if (how == "smooth") g.smooth = true;
    else if (how != "linear") p.fail("interpolation", "unknown interpolation \"" + how + "\" (expected linear or smooth)");
  }
  return g;
}

// "pin": an array of vertex indices (one group, held in place), one group as an object, or an
// array of group objects.
void read_pin(const Object& body, Body* b) {
  const nlohmann::json& pin = body.raw("pin");
  const std::string ptr = body.child("pin");
  const char* forms =
      "an array of vertex indices, an object with \"vertices\" and/or \"box\" (and \"velocity\", \"angular_velocity\", "
      "\"centre\", \"oscillation\", \"keyframes\"), or an array of such objects";
  if (pin.is_object()) {
    b->pins.push_back(read_pin_group(Object(pin, body.source(), ptr)));
  } else if (pin.is_array() && !pin.empty() && pin[0].is_object()) {
    for (std::size_t k = 0; k < pin.size(); ++k) {
      const std::string at = ptr + "/" + std::to_string(k);
      if (!pin[k].is_object())
        throw InputError(body.source(), 0, at, std::string("expected a pin group object like the first, got ") + json::describe(pin[k]));
      b->pins.push_back(read_pin_group(Object(pin[k], body.source(), at)));
    }
  } else if (pin.is_array()) {
    Body::PinGroup g;
    g.pointer = ptr;
    read_pin_list(pin, ptr, body.source(), &g);
    b->pins.push_back(std::move(g));
  } else {
    body.fail("pin", std::string("expected ") + forms + ", got " + json::describe(pin));
  }
}

// "attach": one group object {"to", "vertices" and/or "box", "compliance"} or an array of them.
void read_attach(const Object& body, Body* b) {
  const nlohmann::json& a = body.raw("attach");
  const std::string ptr = body.child("attach");
  auto group = [&](const nlohmann::json& j, const std::string& at) {
    if (!j.is_object())
      throw InputError(body.source(), 0, at, "expected an attach group {\"to\", \"vertices\" and/or \"box\"}, got " + json::describe(j));
    const Object p(j, body.source(), at);
    p.only({"to", "vertices", "box", "compliance"});
    Body::AttachGroup g;
    g.pointer = at;
    if (!p.has("to")) p.fail_here("give \"to\": the index of the body the vertices are attached to");
    g.to = p.integer("to", 0, 0, std::numeric_limits<int>::max());
    if (!p.has("vertices") && !p.has("box")) p.fail_here("give \"vertices\" (mesh vertex indices), \"box\" (a world box), or both");
    if (p.has("vertices")) {
      const nlohmann::json& list = p.raw("vertices");
      if (!list.is_array()) p.fail("vertices", "expected an array of vertex indices, got " + json::describe(list));
      read_pin_list(list, p.child("vertices"), p.source(), &g, "attached");
    }
    if (p.has("box")) g.box = read_box(p);
    g.compliance = p.non_negative("compliance", 0.0);
    if (g.compliance > 0 && !std::isfinite(1.0 / g.compliance))
      p.fail("compliance", "positive but so small that its stiffness 1 / compliance overflows a double; give 0 for a rigid attachment");
    b->attach.push_back(std::move(g));
  };
  if (a.is_object()) {
    group(a, ptr);
  } else if (a.is_array() && !a.empty()) {
    for (std::size_t k = 0; k < a.size(); ++k) group(a[k], ptr + "/" + std::to_string(k));
  } else {
    body.fail("attach", "expected an attach group object or a non-empty array of them, got " + json::describe(a));
  }
}

Body read_body(const Object& o, const std::string& source) {
  o.only({"mesh", "translate", "rotate_deg", "scale", "velocity", "density", "edge_compliance", "volume_compliance", "friction",
          "young_modulus", "poisson_ratio", "pin", "attach"});
  Body b;
  b.mesh = o.string("mesh");
  if (b.mesh.empty()) o.fail("mesh", "the mesh path is empty");
  namespace fs = std::filesystem;
  const fs::path base = source.empty() ? fs::current_path() : fs::path(source).parent_path();
  b.mesh_path = fs::path(b.mesh).is_absolute() ? b.mesh : (base / b.mesh).lexically_normal().string();
  b.translate = o.vec3("translate", b.translate);
  b.rotate_deg = o.vec3("rotate_deg", b.rotate_deg);
  b.scale = o.positive("scale", 1.0);
  b.velocity = o.vec3("velocity", b.velocity);
  b.density = o.positive("density", b.density);
  b.edge_compliance = o.non_negative("edge_compliance", 0.0);
  b.volume_compliance = o.non_negative("volume_compliance", 0.0);
  // A compliance is 0 (rigid) or the inverse of a stiffness a double holds: 1e-320 (a subnormal)
  // has the stiffness inf, and the diagnostics' elastic energy C² / (2 α) was inf at rest.
  for (const auto& [key, a] : {std::pair{"edge_compliance", b.edge_compliance}, std::pair{"volume_compliance", b.volume_compliance}}) {
    if (a > 0 && !std::isfinite(1.0 / a)) {
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "%s %.3g is positive but below %.3g, where its stiffness 1 / compliance overflows a double; give 0 for a rigid constraint",
                    key, a, 1.0 / std::numeric_limits<double>::max());
      o.fail(key, buf);
    }
  }
  if (o.has("friction")) {
    const Object f(o.raw("friction"), o.source(), o.child("friction"));
    f.only({"static", "dynamic"});
    b.static_friction = f.non_negative("static", 0.0);
    b.dynamic_friction = f.non_negative("dynamic", 0.0);
    if (b.dynamic_friction > b.static_friction)
      f.fail("dynamic", "dynamic friction must not exceed static friction");
  }
  if (o.has("young_modulus")) b.young_modulus = o.positive("young_modulus");
  if (o.has("poisson_ratio")) {
    const double nu = o.number("poisson_ratio");
    if (nu < 0 || nu >= 0.5) o.fail("poisson_ratio", "must be in [0, 0.5)");
    b.poisson_ratio = nu;
  }
  if (o.has("pin")) read_pin(o, &b);
  if (o.has("attach")) read_attach(o, &b);
  if (b.young_modulus.has_value() != b.poisson_ratio.has_value())
    o.fail(b.young_modulus ? "young_modulus" : "poisson_ratio",
           "young_modulus and poisson_ratio go together: give both for a Neo-Hookean body, or neither");
  return b;
}

Physics read_physics(const Object& o) {
  o.only({"dt", "substeps", "iterations", "gravity", "ground", "damping", "sleep", "body_contacts", "edge_contacts", "solver"});
  Physics p;
  p.dt = o.positive("dt", p.dt);
  p.substeps = o.integer("substeps", p.substeps, 1, Physics::kMaxSubsteps);
  p.iterations = o.integer("iterations", p.iterations, 1, Physics::kMaxSubsteps);
  // XPBD divides compliances by h², h = dt / substeps, and moves particles by g h²: both need h² to
  // be a normal double. A dt of 1e-300 s made h² 0, α / h² inf, and the reference's first sweep NaN.
  const double h = p.dt / p.substeps;
  if (!(h * h >= std::numeric_limits<double>::min() && std::isfinite(h * h))) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "the substep dt / substeps = %.3g s has a square of %.3g s^2, outside the normal doubles that XPBD "
                  "divides compliances by (substeps between 1.5e-154 and 1.3e+154 s)",
                  h, h * h);
    o.fail(o.has("dt") ? "dt" : "substeps", buf);
  }
  p.gravity = o.vec3("gravity", p.gravity);
  if (o.has("ground")) {
    const Object g(o.raw("ground"), o.source(), o.child("ground"));
    g.only({"height"});
    p.ground_height = g.number("height", 0.0);
  }
  p.damping = o.non_negative("damping", 0.0);
  if (o.has("sleep")) {
    const Object sl(o.raw("sleep"), o.source(), o.child("sleep"));
    sl.only({"speed", "frames"});
    p.sleep_speed = sl.positive("speed");
    p.sleep_frames = sl.integer("frames", p.sleep_frames, 1, 1000000);
  }
  p.body_contacts = o.boolean("body_contacts", p.body_contacts);
  p.edge_contacts = o.boolean("edge_contacts", p.edge_contacts);
  const std::string solver = o.string("solver", "gauss_seidel");
  if (solver == "gauss_seidel") p.solver = Physics::Solver::GaussSeidel;
  else if (solver == "direct") p.solver = Physics::Solver::Direct;
  else o.fail("solver", "unknown solver \"" + solver + "\" (expected gauss_seidel or direct)");
  return p;
}

}  // namespace

Scene parse_scene(const std::string& text, const std::string& source) {
  const nlohmann::json j = json::parse(text, source);
  const Object root(j, source, "");
  root.only({"camera", "lights", "render", "sdf", "bodies", "physics"});
  Scene s;
  s.source = source;
  if (root.has("camera")) s.camera = read_camera(Object(root.raw("camera"), source, "/camera"));
  if (root.has("lights")) {
    const nlohmann::json& ls = root.raw("lights");
    if (!ls.is_array()) root.fail("lights", "expected an array of lights, got " + json::describe(ls));
    for (std::size_t i = 0; i < ls.size(); ++i)
      s.lights.push_back(read_light(Object(ls[i], source, "/lights/" + std::to_string(i))));
  }
  if (root.has("render")) s.render = read_render(Object(root.raw("render"), source, "/render"));
  if (root.has("sdf")) s.sdf = read_node(root.raw("sdf"), source, "/sdf", 0);
  if (root.has("bodies")) {
    const nlohmann::json& bs = root.raw("bodies");
    if (!bs.is_array()) root.fail("bodies", "expected an array of bodies, got " + json::describe(bs));
    for (std::size_t i = 0; i < bs.size(); ++i)
      s.bodies.push_back(read_body(Object(bs[i], source, "/bodies/" + std::to_string(i)), source));
  }
  if (root.has("physics")) s.physics = read_physics(Object(root.raw("physics"), source, "/physics"));
  return s;
}

Scene load_scene(const std::string& path) { return parse_scene(io::read_file(path), path); }

SdfNode sdf_from_json(const nlohmann::json& j, const std::string& source, const std::string& pointer) {
  return read_node(j, source, pointer, 0);
}

SdfNode parse_sdf_json(const std::string& json_text, const std::string& source, const std::string& pointer) {
  return read_node(json::parse(json_text, source), source, pointer, 0);
}

}  // namespace softmarch
