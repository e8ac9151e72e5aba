// softmarch/core/image_compare.h — the metrics that compare two renders: colour per channel,
// depth maps (hit/miss agreement and depth error), silhouette masks, and heat maps.
#pragma once

#include <cstdint>

#include "core/image.h"

namespace softmarch {

// Pixels whose 3×3 neighbourhood is all-hit or all-miss in every given depth map (a miss is
// +inf; NaN, a capped ray, counts as neither and is excluded with its neighbours) and, where it
// hits, has no depth jump larger than `jump` × t (an occluding edge between two surfaces): the
// pixels "away from silhouettes". 1 channel, 1 = keep.
Image interior_mask(const Image& depth_a, const Image* depth_b = nullptr, double jump = 0.1);

struct ColorDiff {
  std::int64_t pixels = 0;      // compared (inside the mask)
  std::int64_t over = 0;        // pixels with some channel differing by more than tol
  double fraction_over = 0;     // over / pixels
  double max_abs = 0, mean_abs = 0;  // over channels of compared pixels
  double psnr_db = 0;           // 10 log10(1 / MSE), values clamped to [0, 1] first; inf when equal
};
// Both images clamped to [0, 1] (as a PNG stores them). `heat`, when given, gets the per-pixel
// max channel difference (1 channel). `mask` (1 channel, nonzero = compare) may be null.
ColorDiff compare_color(const Image& a, const Image& b, double tol, const Image* mask = nullptr, Image* heat = nullptr);

struct DepthDiff {
  std::int64_t pixels = 0;          // compared (inside the mask)
  std::int64_t both_hit = 0;
  std::int64_t hit_miss = 0;        // one hits (finite), the other misses (+inf)
  std::int64_t nan_a = 0, nan_b = 0;  // capped rays
  std::int64_t over = 0;            // both hit and |Δt| > tol
  double max_abs = 0, mean_abs = 0;  // over both-hit pixels
};
DepthDiff compare_depth(const Image& a, const Image& b, double tol, const Image* mask = nullptr, Image* heat = nullptr);

// The pixels of `mask` whose 3×3 neighbours' normals (3 channels, zero where no hit) all lie
// within `crease` radians of their own: away from edges and creases. 1 channel.
Image smooth_mask(const Image& normals, const Image& mask, double crease = 0.25);

struct NormalDiff {
  std::int64_t pixels = 0;  // compared: inside the mask, both normals nonzero
  std::int64_t over = 0;    // angle > tol
  double max_angle = 0, mean_angle = 0;  // radians
};
// Angles between two normal images (3 channels, zero where there is no hit).
NormalDiff compare_normals(const Image& a, const Image& b, double tol, const Image* mask = nullptr, Image* heat = nullptr);

// A heat map of a 1-channel difference image: 0 black, through red and yellow, to white at
// `scale` (and above). 3 channels.
Image heat_map(const Image& diff, double scale);

}  // namespace softmarch
