// softmarch/reference/delaunay/delaunay.h — the reference incremental Delaunay tetrahedralizer.
#pragma once

#include <span>

#include "core/backend.h"
#include "core/delaunay.h"

namespace softmarch::ref {

// Bowyer–Watson insertion in a fixed biased random order (delaunay.cpp). points: #P × 3. Throws InputError for
// a coordinate distinct_points() refuses, NumericalError if an internal invariant breaks (a bug:
// it has never been seen).
DelaunayResult delaunay(std::span<const Vec3d> points, const DelaunayOptions& opts = {});

void register_delaunay_backend(Registry& r);

}  // namespace softmarch::ref
