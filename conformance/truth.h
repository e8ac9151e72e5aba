// softmarch/conformance/truth.h — independent closed-form signed distances, written without the
// reference's formulas: closest points by clamping (boxes), distances to 2D profiles in the
// meridian half-plane (solids of revolution), point-triangle distances (octahedron) and Eberly's
// robust root finder for the exact distance to an ellipsoid ("Distance from a Point to an
// Ellipse, an Ellipsoid, or a Hyperellipsoid", Geometric Tools, 2013).
#pragma once

#include <optional>

#include "core/math.h"
#include "core/sdf_node.h"

namespace softmarch::conform {

// The exact signed distance to the zero set of `n`, when the node is a primitive, or an exact-
// preserving operator (round, onion, transforms) over one; nullopt otherwise. For the ellipsoid
// this is the true Euclidean distance (the reference's formula only approximates it).
std::optional<double> closed_form_distance(const SdfNode& n, const Vec3d& p);
bool has_closed_form(const SdfNode& n);

// Exact distance from p to the ellipsoid with semi-axes `radii` (signed: negative inside).
double ellipsoid_distance(const Vec3d& radii, const Vec3d& p);

}  // namespace softmarch::conform
