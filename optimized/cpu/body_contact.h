// softmarch/optimized/cpu/body_contact.h — the reference's contacts between bodies
// (reference/xpbd/body_contact.h: the same rule, the same arithmetic, the same bits) with a search
// that keeps a box hierarchy per body instead of building a grid per pair. body_contact.cpp says
// why the two find the same contacts.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <vector>

#include "core/math.h"
#include "reference/xpbd/body_contact.h"

namespace softmarch::opt {

class ContactSearch {
 public:
  // The rule's meshes; x0, the positions the hierarchies' order is taken from (any order gives the
  // same contacts; a coherent one prunes more). Keeps a reference to `rule`.
  ContactSearch(const ref::BodyContacts& rule, const std::vector<Vec3d>& x0);
  // Body b's positions changed outside resolve (the sweeps of a new substep): its displacement
  // since its boxes were taken is measured again at its next use, and its triangle boxes refit.
  void invalidate(int b) {
    bodies_[static_cast<std::size_t>(b)].slack_current = false;
    bodies_[static_cast<std::size_t>(b)].tris_stale = true;
  }
  // ref::BodyContacts::resolve(a, b, box_a, box_b, x, inv_mass, touched, x_prev, held, last, part), bit
  // for bit: the same contacts pushed in the same order, the same friction. Reads and writes only
  // a's and b's state (and `held`, the pair's), so pairs that share no body may run concurrently.
  int resolve(int a, int b, const Aabb& box_a, const Aabb& box_b, Vec3d* x, const double* inv_mass, char* touched,
              const Vec3d* x_prev, ref::BodyContacts::HeldList* held = nullptr, bool last = true,
              ref::BodyContacts::Part part = ref::BodyContacts::Part::Both);
  // How many times the hierarchies were rebuilt (the rest of the time they were grown).
  long rebuilds() const;
  // How many times a pair's edge candidates were taken again after its pushes moved a body past
  // the reach the list was taken with.
  long candidates_retaken() const { return retaken_; }

 private:
  // Boxes over items (tets or triangles) in a fixed leaf order: level 0 holds each item's box,
  // level l + 1 the union of each run of kFan nodes of level l, up to a top of at most kFan.
  struct Tree {
    std::vector<int> item;                 // leaf slot → item index
    std::vector<std::vector<Aabb>> level;  // level[0][slot], ..., level.back() (the top)
    // The tet tree's boxes in float, rounded outward, in groups of kFan nodes (a node's children,
    // tested 8 at a time; a level's last group padded with empty boxes): group g of level l is
    // the 6 × 8 floats at cull[48 (cull_group[l] + g)], lo x, y, z then hi x, y, z, 8 lanes each.
    std::vector<float> cull;
    std::vector<std::size_t> cull_group;
    std::vector<Vec3d> x_built;   // the positions the boxes were taken at (the body's vertices)
    Vec3d shift = Vec3d::Zero();  // the boxes stand for x_built + shift (the body's translation)
    double slack = 0;             // ≥ how far (per axis) any vertex is from x_built + shift
  };
  struct Body {
    Tree tets, tris;
    bool slack_current = false;  // the trees' slacks hold for the positions now
    bool tris_stale = true;      // invalidate() was called: refit the triangle tree at the next measure
    double big = 0;              // the largest |coordinate| slack was measured at
    double rebuild_at = 0;       // a slack above this rebuilds the boxes instead
    std::vector<Vec3d> start;    // the positions at the pair's start, once a push has moved them
    std::vector<std::array<int, 3>> tri_edges;  // surface triangle → its edges' indices in boundary_edges
    std::vector<unsigned> edge_mark;           // edge_candidates' marks, one per boundary edge
    unsigned mark = 0;
    std::vector<int> candidates;  // edge_candidates' list, while the body is a pair's A
    bool moved_in_pair = false;
    bool built = false;
    long rebuilds = 0;
  };
  void rebuild(int b, const Vec3d* x);  // both trees, at x
  void refit_tris(int b, const Vec3d* x);
  void measure(int b, const Vec3d* x);
  Vec3d at_start(const Body& B, int b, int v, const Vec3d* x) const;
  bool inside(int b, const Vec3d& p, const Vec3d* x) const;
  // The lowest-indexed of b's boundary triangles nearest to p (the rule's choice), its barycentric
  // coordinates in *beta; `moved` bounds how far b's vertices moved since the pair's start.
  std::size_t nearest(int b, const Vec3d& p, const Vec3d* x, double moved, Vec3d* beta) const;
  // The parameters of segment p → q where it crosses b's boundary triangles (the rule's
  // segment_crossing), appended to ts in the tree's order.
  void crossings(int b, const Vec3d& p, const Vec3d& q, const Vec3d* x, double moved,
                 std::vector<double>& ts) const;
  // The boundary edges of a (indices into the rule's boundary_edges(a), ascending, from `from` on)
  // that can meet a boundary triangle of b and the region now, given that a's vertices lie within
  // grow_a (per axis) of where a's boxes were taken and b's within grow_b; every other edge has no
  // crossing with b (the rule skips it). Written to out.
  void edge_candidates(int a, int b, const Aabb& region, double grow_a, double grow_b, int from, std::vector<int>& out);

  const ref::BodyContacts& rule_;
  std::vector<Body> bodies_;
  std::atomic<long> retaken_{0};
};

namespace detail {
// One group of ContactSearch's float boxes: the first n (≤ 8) of `boxes` as 6 × 8 floats at g (lo
// x, y, z rounded down, then hi x, y, z rounded up, 8 lanes each; lanes from n on empty boxes),
// one bound at a time, or 8 at a time with AVX-512 where the CPU has it (available()); the same
// bits.
void cull_group_scalar(const Aabb* boxes, std::size_t n, float* g);
void cull_group_avx512(const Aabb* boxes, std::size_t n, float* g);
bool cull_group_avx512_available();
// The floats x for which the double sum o + x, rounded, lies in [lo, hi] all lie in [*flo, *fhi]:
// [lo − o, hi − o] widened by 1e-6 of the numbers' size, more than the roundings of that sum, of
// these differences and of their rounding to float (to nearest; beyond float's range the
// infinity or largest float on the safe side). False, and nothing set, where lo, hi or o is not
// finite. The body pass tests a body's float positions so before its double test (any_vertex_in).
bool float_interval_of_sum(double lo, double hi, double o, float* flo, float* fhi);
}  // namespace detail

}  // namespace softmarch::opt
