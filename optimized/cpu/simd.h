// softmarch/optimized/cpu/simd.h — 8 float lanes. With SOFTMARCH_SIMD_AVX2 it wraps __m256;
// otherwise it is a plain array with loops: the readable scalar fallback, built and tested with
// SIMD switched off (CMake option SOFTMARCH_SIMD=OFF), giving the same bits (same IEEE operations
// lane by lane, no FMA: the build passes -ffp-contract=off).
#pragma once

#include <cmath>
#include <cstring>

#if SOFTMARCH_SIMD_AVX2
#include <immintrin.h>
#endif

namespace softmarch::simd {

inline constexpr int kLanes = 8;

#if SOFTMARCH_SIMD_AVX2
struct F8 {
  __m256 v;
  F8() : v(_mm256_setzero_ps()) {}
  F8(float s) : v(_mm256_set1_ps(s)) {}  // NOLINT: broadcast on purpose
  explicit F8(__m256 x) : v(x) {}
  static F8 load(const float* p) { return F8(_mm256_loadu_ps(p)); }
  void store(float* p) const { _mm256_storeu_ps(p, v); }
};
struct M8 {
  __m256 v;
};
inline F8 operator+(F8 a, F8 b) { return F8(_mm256_add_ps(a.v, b.v)); }
inline F8 operator-(F8 a, F8 b) { return F8(_mm256_sub_ps(a.v, b.v)); }
inline F8 operator*(F8 a, F8 b) { return F8(_mm256_mul_ps(a.v, b.v)); }
inline F8 operator/(F8 a, F8 b) { return F8(_mm256_div_ps(a.v, b.v)); }
inline F8 operator-(F8 a) { return F8(_mm256_xor_ps(a.v, _mm256_set1_ps(-0.0f))); }
inline F8 min(F8 a, F8 b) { return F8(_mm256_min_ps(a.v, b.v)); }
inline F8 max(F8 a, F8 b) { return F8(_mm256_max_ps(a.v, b.v)); }
inline F8 abs(F8 a) { return F8(_mm256_andnot_ps(_mm256_set1_ps(-0.0f), a.v)); }
inline F8 sqrt(F8 a) { return F8(_mm256_sqrt_ps(a.v)); }
inline F8 floor(F8 a) { return F8(_mm256_floor_ps(a.v)); }
inline M8 operator<(F8 a, F8 b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_LT_OQ)}; }
inline M8 operator>(F8 a, F8 b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_GT_OQ)}; }
inline M8 operator&&(M8 a, M8 b) { return {_mm256_and_ps(a.v, b.v)}; }
inline F8 select(M8 m, F8 a, F8 b) { return F8(_mm256_blendv_ps(b.v, a.v, m.v)); }
#else
struct F8 {
  float v[kLanes];
  F8() : v{} {}
  F8(float s) {  // NOLINT: broadcast on purpose
    for (float& x : v) x = s;
  }
  static F8 load(const float* p) {
    F8 r;
    std::memcpy(r.v, p, sizeof r.v);
    return r;
  }
  void store(float* p) const { std::memcpy(p, v, sizeof v); }
};
struct M8 {
  bool v[kLanes];
};
#define SM_LANEWISE(expr)               \
  F8 r;                                 \
  for (int i = 0; i < kLanes; ++i) r.v[i] = (expr); \
  return r
inline F8 operator+(F8 a, F8 b) { SM_LANEWISE(a.v[i] + b.v[i]); }
inline F8 operator-(F8 a, F8 b) { SM_LANEWISE(a.v[i] - b.v[i]); }
inline F8 operator*(F8 a, F8 b) { SM_LANEWISE(a.v[i] * b.v[i]); }
inline F8 operator/(F8 a, F8 b) { SM_LANEWISE(a.v[i] / b.v[i]); }
inline F8 operator-(F8 a) { SM_LANEWISE(-a.v[i]); }
// min/max follow the x86 convention min(a, b) = a < b ? a : b, so both builds give the same bits.
inline F8 min(F8 a, F8 b) { SM_LANEWISE(a.v[i] < b.v[i] ? a.v[i] : b.v[i]); }
inline F8 max(F8 a, F8 b) { SM_LANEWISE(a.v[i] > b.v[i] ? a.v[i] : b.v[i]); }
inline F8 abs(F8 a) { SM_LANEWISE(std::fabs(a.v[i])); }
inline F8 sqrt(F8 a) { SM_LANEWISE(std::sqrt(a.v[i])); }
inline F8 select(M8 m, F8 a, F8 b) { SM_LANEWISE(m.v[i] ? a.v[i] : b.v[i]); }
inline F8 floor(F8 a) { SM_LANEWISE(std::floor(a.v[i])); }
#undef SM_LANEWISE
inline M8 operator<(F8 a, F8 b) {
  M8 m;
  for (int i = 0; i < kLanes; ++i) m.v[i] = a.v[i] < b.v[i];
  return m;
}
inline M8 operator>(F8 a, F8 b) { return b < a; }
inline M8 operator&&(M8 a, M8 b) {
  M8 m;
  for (int i = 0; i < kLanes; ++i) m.v[i] = a.v[i] && b.v[i];
  return m;
}
#endif

inline F8 clamp(F8 x, F8 lo, F8 hi) { return min(max(x, lo), hi); }

// Mask helpers: lane bits (bit i set when lane i is true), any lane, or, and-not, comparisons.
#if SOFTMARCH_SIMD_AVX2
inline int bits(M8 m) { return _mm256_movemask_ps(m.v); }
inline M8 operator||(M8 a, M8 b) { return {_mm256_or_ps(a.v, b.v)}; }
inline M8 andnot(M8 a, M8 b) { return {_mm256_andnot_ps(b.v, a.v)}; }  // a && !b
inline M8 operator<=(F8 a, F8 b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_LE_OQ)}; }
inline M8 operator>=(F8 a, F8 b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_GE_OQ)}; }
inline M8 operator==(F8 a, F8 b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_EQ_OQ)}; }
inline M8 from_bits(int b) {
  const __m256i lane = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
  const __m256i m = _mm256_and_si256(_mm256_set1_epi32(b), lane);
  return {_mm256_castsi256_ps(_mm256_cmpeq_epi32(m, lane))};
}
#else
inline int bits(M8 m) {
  int b = 0;
  for (int i = 0; i < kLanes; ++i) b |= m.v[i] ? 1 << i : 0;
  return b;
}
inline M8 from_bits(int b) {
  M8 m;
  for (int i = 0; i < kLanes; ++i) m.v[i] = (b >> i) & 1;
  return m;
}
inline M8 operator||(M8 a, M8 b) { return from_bits(bits(a) | bits(b)); }
inline M8 andnot(M8 a, M8 b) { return from_bits(bits(a) & ~bits(b)); }
inline M8 operator<=(F8 a, F8 b) {
  M8 m;
  for (int i = 0; i < kLanes; ++i) m.v[i] = a.v[i] <= b.v[i];
  return m;
}
inline M8 operator>=(F8 a, F8 b) { return b <= a; }
inline M8 operator==(F8 a, F8 b) {
  M8 m;
  for (int i = 0; i < kLanes; ++i) m.v[i] = a.v[i] == b.v[i];
  return m;
}
#endif
inline bool any(M8 m) { return bits(m) != 0; }

}  // namespace softmarch::simd

namespace softmarch::simd {
// The lane operations under the names the shared interpreter (sdf_interp.h) uses.
inline F8 vmin(F8 a, F8 b) { return min(a, b); }
inline F8 vmax(F8 a, F8 b) { return max(a, b); }
inline F8 vabs(F8 a) { return abs(a); }
inline F8 vsqrt(F8 a) { return sqrt(a); }
inline F8 vfloor(F8 a) { return floor(a); }
inline F8 vselect(M8 m, F8 a, F8 b) { return select(m, a, b); }
#if SOFTMARCH_SIMD_AVX2
inline M8 vor(M8 a, M8 b) { return {_mm256_or_ps(a.v, b.v)}; }
#else
inline M8 vor(M8 a, M8 b) {
  M8 m;
  for (int i = 0; i < kLanes; ++i) m.v[i] = a.v[i] || b.v[i];
  return m;
}
#endif
}  // namespace softmarch::simd

namespace softmarch::simd {
// Positions stored as 4 floats per particle (x, y, z, 0), a particle i at q + 4 i. The particles
// are named by their offsets off[l] = 4 i (so an address is q + off, with no multiply). gather3
// loads the three coordinates of the particles at off[0..8) into lanes; scatter3 stores lane
// values as their coordinates (and 0 as the fourth float). The particles of one scatter3 must be
// distinct, except for one to which every lane writes the same value (the dummy of padded groups).
#if SOFTMARCH_SIMD_AVX2
[[gnu::always_inline]] inline __m256 load_pair(const float* q, int a, int b) {
  return _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(q + a)), _mm_loadu_ps(q + b), 1);
}
[[gnu::always_inline]] inline void gather3(const float* q, const int* off, F8* x, F8* y, F8* z) {
  const __m256 r0 = load_pair(q, off[0], off[4]), r1 = load_pair(q, off[1], off[5]), r2 = load_pair(q, off[2], off[6]),
               r3 = load_pair(q, off[3], off[7]);
  const __m256 t0 = _mm256_unpacklo_ps(r0, r1), t1 = _mm256_unpackhi_ps(r0, r1);  // x0 x1 y0 y1 | z0 z1 . .
  const __m256 t2 = _mm256_unpacklo_ps(r2, r3), t3 = _mm256_unpackhi_ps(r2, r3);
  x->v = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0));
  y->v = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2));
  z->v = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0));
}
[[gnu::always_inline]] inline void scatter3(float* q, const int* off, F8 x, F8 y, F8 z) {
  const __m256 zero = _mm256_setzero_ps();
  const __m256 t0 = _mm256_unpacklo_ps(x.v, y.v), t1 = _mm256_unpackhi_ps(x.v, y.v);
  const __m256 t2 = _mm256_unpacklo_ps(z.v, zero), t3 = _mm256_unpackhi_ps(z.v, zero);
  const __m256 r[4] = {_mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0)), _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2)),
                       _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0)), _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2))};
  for (int l = 0; l < 4; ++l) {
    _mm_storeu_ps(q + off[l], _mm256_castps256_ps128(r[l]));
    _mm_storeu_ps(q + off[l + 4], _mm256_extractf128_ps(r[l], 1));
  }
}
// The same transposes for 8 consecutive particles: q[0..32) = x0 y0 z0 0 x1 y1 z1 0 ... (store_xyz0)
// and back (load_xyz).
[[gnu::always_inline]] inline void store_xyz0(float* q, F8 x, F8 y, F8 z) {
  const __m256 zero = _mm256_setzero_ps();
  const __m256 t0 = _mm256_unpacklo_ps(x.v, y.v), t1 = _mm256_unpackhi_ps(x.v, y.v);
  const __m256 t2 = _mm256_unpacklo_ps(z.v, zero), t3 = _mm256_unpackhi_ps(z.v, zero);
  const __m256 r0 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0)), r1 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2)),
               r2 = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0)), r3 = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2));
  // r_l holds particles l (low half) and l + 4 (high half).
  _mm256_storeu_ps(q, _mm256_permute2f128_ps(r0, r1, 0x20));
  _mm256_storeu_ps(q + 8, _mm256_permute2f128_ps(r2, r3, 0x20));
  _mm256_storeu_ps(q + 16, _mm256_permute2f128_ps(r0, r1, 0x31));
  _mm256_storeu_ps(q + 24, _mm256_permute2f128_ps(r2, r3, 0x31));
}
[[gnu::always_inline]] inline void load_xyz(const float* q, F8* x, F8* y, F8* z) {
  const __m256 a = _mm256_loadu_ps(q), b = _mm256_loadu_ps(q + 8), c = _mm256_loadu_ps(q + 16), d = _mm256_loadu_ps(q + 24);
  const __m256 r0 = _mm256_permute2f128_ps(a, c, 0x20), r1 = _mm256_permute2f128_ps(a, c, 0x31),
               r2 = _mm256_permute2f128_ps(b, d, 0x20), r3 = _mm256_permute2f128_ps(b, d, 0x31);
  const __m256 t0 = _mm256_unpacklo_ps(r0, r1), t1 = _mm256_unpackhi_ps(r0, r1);
  const __m256 t2 = _mm256_unpacklo_ps(r2, r3), t3 = _mm256_unpackhi_ps(r2, r3);
  x->v = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0));
  y->v = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2));
  z->v = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0));
}
#else
inline void store_xyz0(float* q, F8 x, F8 y, F8 z) {
  for (int l = 0; l < kLanes; ++l) {
    q[4 * l] = x.v[l];
    q[4 * l + 1] = y.v[l];
    q[4 * l + 2] = z.v[l];
    q[4 * l + 3] = 0.0f;
  }
}
inline void load_xyz(const float* q, F8* x, F8* y, F8* z) {
  for (int l = 0; l < kLanes; ++l) {
    x->v[l] = q[4 * l];
    y->v[l] = q[4 * l + 1];
    z->v[l] = q[4 * l + 2];
  }
}
inline void scatter3(float* q, const int* off, F8 x, F8 y, F8 z) {
  for (int l = 0; l < kLanes; ++l) {
    float* a = q + off[l];
    a[0] = x.v[l];
    a[1] = y.v[l];
    a[2] = z.v[l];
    a[3] = 0.0f;
  }
}
inline void gather3(const float* q, const int* off, F8* x, F8* y, F8* z) {
  for (int l = 0; l < kLanes; ++l) {
    const float* a = q + off[l];
    x->v[l] = a[0];
    y->v[l] = a[1];
    z->v[l] = a[2];
  }
}
#endif
}  // namespace softmarch::simd
