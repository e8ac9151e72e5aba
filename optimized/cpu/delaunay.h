// softmarch/optimized/cpu/delaunay.h — the optimized incremental Delaunay tetrahedralizer.
#pragma once

#include <span>

#include "core/backend.h"
#include "core/delaunay.h"

namespace softmarch::opt {

// Same interface and the same tet set as ref::delaunay on every input (the same exact predicates
// and symbolic perturbation by input index), built for speed: BRIO rounds in Hilbert order,
// 32-byte tets with encoded neighbour links, filtered predicates, reused cavity buffers, threads.
// opts.threads workers (0: every core) insert the large BRIO rounds in parallel, each in its own
// Hilbert region (docs/delaunay.md). The tets come out in canonical_tets' form, so the result is
// the same bits for any thread count.
DelaunayResult delaunay(std::span<const Vec3d> points, const DelaunayOptions& opts = {});

// The insertion order used: a biased randomized insertion order (Amenta, Choi & Rote 2003), each
// round sorted along a Hilbert curve (Skilling 2004) over the points' bounding box. Exposed for
// tests. `ids` are indices into `points`; the result is a permutation of them.
std::vector<int> brio_hilbert_order(std::span<const Vec3d> points, std::vector<int> ids, std::uint64_t seed);

void register_delaunay_backend(Registry& r);

}  // namespace softmarch::opt
