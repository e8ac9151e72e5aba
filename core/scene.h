// softmarch/core/scene.h — a scene: camera, lights, render settings, the SDF world, soft bodies and
// physics settings. The JSON schema is documented in docs/scene-format.md; every key is checked
// and an error names the file and the JSON pointer.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/math.h"
#include "core/sdf_node.h"

namespace softmarch {

struct Camera {
  Vec3d eye{0, 2, -6}, target{0, 0.5, 0}, up{0, 1, 0};
  double fov_y_deg = 45.0;  // vertical field of view, degrees, in (0, 180)
  int width = 640, height = 360;
};

struct Light {
  enum class Type { Directional, Point };
  enum class Shadow { None, Hard, Soft };
  Type type = Type::Directional;
  Vec3d direction{-0.5, -1, -0.3};  // directional: the direction light travels (normalized at load)
  Vec3d position{0, 5, 0};          // point lights
  Vec3d color{1, 1, 1};
  double intensity = 1.0;
  Shadow shadow = Shadow::None;
  double softness = 16.0;  // Quilez's k in the soft-shadow estimate: larger is harder
};

struct RenderSettings {
  int max_steps = 256;
  double hit_epsilon = 1e-4;   // metres
  double max_distance = 100.0; // metres
  bool ambient_occlusion = false;
  Vec3d background{0.6, 0.7, 0.9};
  int supersample = 1;         // samples per pixel along each axis
  // Shading (core/render.h shade()): ambient term, Blinn-Phong specular weight and exponent.
  double ambient = 0.15;
  double specular = 0.25;
  int shininess = 32;          // integer, so every backend computes the same power by squaring
  double normal_epsilon = 1e-3;  // metres: the tetrahedron technique's offset h
  // Stepping scheme of the optimized renderer: "sphere" (step f/L) or "relaxed" (over-relaxed
  // steps ω·f/L with Keinert et al.'s fall-back). The reference always uses plain sphere tracing.
  bool relaxed = true;
  double relaxation = 1.6;     // ω in [1, 2)
};

// A keyframe of a pin group's path (scene "keyframes"): at `time` (s, > 0) the group is moved by
// `translate` (m) and turned by the rotation vector `rotation` (rad: |θ| about θ/|θ|,
// right-handed; the scene gives degrees) about its centre, both from where it starts at t = 0.
// core/xpbd.h pin_path says how the keyframes are joined.
struct PinKeyframe {
  double time = 0;
  Vec3d translate = Vec3d::Zero(), rotation = Vec3d::Zero();
};

struct Body {
  std::string mesh;           // as written in the scene
  std::string mesh_path;      // resolved against the scene file's folder
  Vec3d translate = Vec3d::Zero();
  Vec3d rotate_deg = Vec3d::Zero();
  double scale = 1.0;
  Vec3d velocity = Vec3d::Zero();   // m/s, the initial velocity of every vertex
  double density = 1000.0;          // kg/m³
  double edge_compliance = 0.0;     // m/N (inverse stiffness of a distance constraint)
  double volume_compliance = 0.0;   // m³/N... see reference/xpbd for the exact convention
  double static_friction = 0.0, dynamic_friction = 0.0;
  std::optional<double> young_modulus;   // Pa, for the Neo-Hookean constraints
  std::optional<double> poisson_ratio;   // in [0, 0.5)
  // Pinned vertices (inverse mass 0), in groups: each group's vertices by mesh index (input order,
  // 0-based) and/or every vertex the placed body has inside a world box (bounds included). A
  // group is held where the placement puts it, or, given a velocity or an angular velocity, moved
  // on the rigid path x(t) = c + v t + R(ω t)(x(0) − c), or through keyframes (core/xpbd.h,
  // PinMotion). build_world checks the indices against the mesh, refuses a box that holds none of
  // its vertices, a vertex in two groups and a path the substeps cannot follow.
  struct PinGroup {
    std::vector<int> vertices;
    std::string vertices_pointer;  // JSON pointer of the index list, for build_world's errors
    std::optional<std::pair<Vec3d, Vec3d>> box;  // min, max (m)
    std::string pointer;           // the group's JSON pointer ("/bodies/0/pin", "/bodies/0/pin/1")
    Vec3d velocity = Vec3d::Zero();           // m/s
    Vec3d angular_velocity = Vec3d::Zero();   // rad/s, about the centre
    std::optional<Vec3d> centre;              // m, world, at t = 0 (absent: the group's centroid)
    // An oscillation added to the path, A (sin(2π f t + φ) − sin φ): amplitude A (m, 0: none),
    // frequency f (Hz), phase φ (rad; the scene gives degrees).
    Vec3d amplitude = Vec3d::Zero();
    double frequency = 0, phase = 0;
    // Keyframes, times increasing (empty: none; the scene refuses them beside a velocity or an
    // angular velocity).
    std::vector<PinKeyframe> keyframes;
    bool smooth = false;  // "interpolation": "smooth" (a cubic through the keyframes) or "linear"
  };
  std::vector<PinGroup> pins;
  // Attachments ("attach"): each group's vertices (mesh indices, which must lie inside body `to`,
  // and/or those inside a world box that also lie inside it) are tied to body `to`, each at the
  // point of `to` where the placement puts it (by barycentric weights in its tet): a constraint of compliance
  // α (m/N) between the vertex and that point, solved in every sweep (core/xpbd.h, Attachment).
  struct AttachGroup {
    std::vector<int> vertices;
    std::string vertices_pointer;
    std::optional<std::pair<Vec3d, Vec3d>> box;
    std::string pointer;  // "/bodies/1/attach" or "/bodies/1/attach/0"
    int to = -1;          // the body attached to (index into the scene's bodies)
    double compliance = 0;
  };
  std::vector<AttachGroup> attach;
};

struct Physics {
  static constexpr int kMaxSubsteps = 100000;  // the scene format's limit (also of iterations)
  double dt = 1.0 / 60.0;  // s per frame
  int substeps = 10;
  int iterations = 1;
  Vec3d gravity{0, -9.81, 0};
  std::optional<double> ground_height;  // a ground plane y = height when present
  double damping = 0.0;                 // 1/s
  // Sleeping (optimized backend only): a body whose every particle moved slower than sleep_speed
  // for sleep_frames frames in a row stops being stepped (velocities 0). 0: never. It sleeps
  // until a body contact touches it (body_contacts).
  double sleep_speed = 0.0;             // m/s
  int sleep_frames = 30;
  // Body against body (every backend): a boundary vertex of one body inside another is pushed out
  // through the other's nearest boundary triangle (reference/xpbd/body_contact.cpp). Off by
  // default: bodies pass through each other, and the contact pass costs (bench/bench_xpbd).
  bool body_contacts = false;
  // With body_contacts: also a boundary edge of one body that passes through another with neither
  // end inside it is pushed out at its deepest crossing (edge contacts, body_contact.cpp). On by
  // default; off, only vertices are tested (faster where many bodies touch: bench/bench_xpbd).
  bool edge_contacts = true;
  // How the constraints of a substep are solved (reference/xpbd): Gauss–Seidel sweeps, one
  // constraint at a time (XPBD as published; every backend), or `direct`: each iteration solves
  // every constraint and contact of the substep together, one Gauss–Newton step of the same XPBD
  // equations through a sparse Cholesky factorization (reference backend only, and not with
  // body_contacts; for mass ratios a local sweep cannot carry, reference/xpbd/direct.cpp).
  enum class Solver { GaussSeidel, Direct };
  Solver solver = Solver::GaussSeidel;
};

struct Scene {
  Camera camera;
  std::vector<Light> lights;
  RenderSettings render;
  std::optional<SdfNode> sdf;
  std::vector<Body> bodies;
  Physics physics;
  std::string source;  // file it was read from ("" for a string)
};

// Reads and validates a scene file. Throws InputError with file:line for JSON syntax errors and
// the JSON pointer for everything else.
Scene load_scene(const std::string& path);
// The same from text; `source` names it in messages and resolves relative mesh paths.
Scene parse_scene(const std::string& text, const std::string& source);

// Parses an SDF node from JSON text (the value of a scene's "sdf" key); `pointer` prefixes
// messages. Used by the conformance cases.
SdfNode parse_sdf_json(const std::string& json_text, const std::string& source, const std::string& pointer);

}  // namespace softmarch
