// softmarch/reference/raymarch/raymarch.h — the reference sphere tracer (Hart 1996), double
// precision, one ray at a time, the whole SDF tree evaluated at every step. Shading, shadows and
// ambient occlusion as core/render.h and docs/raymarch.md define them.
#pragma once

#include <cstdint>

#include "core/backend.h"
#include "core/render.h"
#include "core/scene.h"

namespace softmarch::ref {

// The field a ray sees: the tree, its Lipschitz bound L, and its number of primitives (the unit
// of RenderStats::sdf_evaluations).
struct TracedField {
  const SdfNode* tree = nullptr;
  double lipschitz = 1.0;
  int leaves = 1;
  explicit TracedField(const SdfNode& t);
  double operator()(const Vec3d& p, std::int64_t* evals) const;  // f(p) / L, a distance lower bound
};

enum class RayStatus { Hit, Miss, Capped, Inside };
struct RayResult {
  RayStatus status = RayStatus::Miss;
  double t = kInf;
  int steps = 0;
};

// Plain sphere tracing along o + t·d (|d| = 1): t += f/L until f/L < ε (hit), t > max_distance
// (miss) or max_steps steps (capped). f(o) < 0 is a hit at t = 0 (Inside).
RayResult sphere_trace(const TracedField& f, const Vec3d& o, const Vec3d& d, const RenderSettings& rs,
                       std::int64_t* evals);
// Unit normal by the tetrahedron technique: n ∝ Σ_k k·f(p + h·k), k ∈ {(1,−1,−1), (−1,−1,1),
// (−1,1,−1), (1,1,1)} (Quilez, "normals for an SDF").
Vec3d tetrahedron_normal(const TracedField& f, const Vec3d& p, double h, std::int64_t* evals);
// Shadow factor along o + t·l for t in (0, max_t): 0 when the march reaches f/L < ε, else 1
// (hard) or Aaltonen's improved estimate min(k·d/(t − y)) (soft, Quilez "soft shadows").
// *capped is set when max_steps steps ended the march (the factor so far is returned).
double hard_shadow(const TracedField& f, const Vec3d& o, const Vec3d& l, double max_t, const RenderSettings& rs,
                   std::int64_t* evals, bool* capped);
double soft_shadow(const TracedField& f, const Vec3d& o, const Vec3d& l, double max_t, double k,
                   const RenderSettings& rs, std::int64_t* evals, bool* capped);
// Quilez's five-sample ambient occlusion along the normal: 1 − 3·Σ_i 0.95^i (h_i − f(p + h_i n)),
// h_i = 0.01 + 0.03 i, clamped to [0, 1].
double ambient_occlusion(const TracedField& f, const Vec3d& p, const Vec3d& n, std::int64_t* evals);
// The shadow ray's origin: the hit point moved off the surface along n by this many ε.
inline constexpr double kShadowOffsetEpsilons = 10.0;

// Renders the scene's SDF world with `camera` (its size, or opts.width × opts.height).
RenderResult render(const Scene& scene, const Camera& camera, const RenderOptions& opts);

void register_render_backend(Registry& r);

}  // namespace softmarch::ref
