// softmarch/reference/xpbd/xpbd.h — the reference XPBD soft-body solver (double precision, flat
// arrays, Gauss–Seidel in a fixed order). The algorithm and every convention are in xpbd.cpp.
#pragma once

#include <map>
#include <memory>
#include <optional>

#include "core/backend.h"
#include "core/xpbd.h"
#include "reference/xpbd/body_contact.h"

namespace softmarch::ref {

struct DirectWorkspace;  // direct.cpp

struct XpbdOptions {
  // Classic PBD instead of XPBD, for the comparison test only: λ is not accumulated, compliance is
  // ignored, and each projection is scaled by `pbd_stiffness` in (0, 1] (Müller et al. 2007).
  bool pbd = false;
  double pbd_stiffness = 1.0;
};

class ReferenceSimulation final : public Simulation {
 public:
  explicit ReferenceSimulation(const SoftBodyWorld& world, XpbdOptions opts = {});
  void step_frame() override;
  SimState state() const override;
  std::string trouble() const override;
  // One substep of length h (s); step_frame() makes physics.substeps of them.
  void substep(double h);

 private:
  void solve_distance(std::size_t e, double h);
  void solve_volume(std::size_t t, double h);
  void solve_neo_hookean(std::size_t t, double h);
  // Projects particle i out of the ground and the SDF world; static friction unless `friction` is
  // false (after the direct solve, which has friction in its system).
  void solve_collisions(std::size_t i, bool friction = true);
  // A constraint's current value and position gradients (the conventions of xpbd.cpp), shared by
  // the sweeps and the direct solve: edge e's compliance with the inversion recovery's softening;
  // tet t's volume V (returned) and ∇V; its Neo-Hookean pair (false when F = 0: no gradient).
  double edge_compliance(std::size_t e, double h) const;
  double volume_gradients(std::size_t t, Vec3d* grad) const;
  bool neo_hookean_gradients(std::size_t t, double& CD, double& CH, Vec3d* gD, Vec3d* gH) const;
  void solve_kinetic_friction(std::size_t i);
  void solve_attachment(std::size_t j, double h);
  void solve_velocities(double h);
  // physics.solver = direct: one iteration of every constraint and contact together (direct.cpp).
  // first, last: the substep's first iteration (geometric stiffness), its last (body friction).
  void solve_direct(double h, bool first, bool last);
  // A substep's step 2 (every multiplier 0, the contact records cleared) and step 3 under the
  // Gauss–Seidel sweeps, apart so that a substep the direct solve could not take is solved again.
  void clear_multipliers_and_contacts();
  void sweeps(double h);
  // Δλ = (−C − α̃ λ) / (Σ w_i |∇C_i|² + α̃) and x_i += w_i ∇C_i Δλ for the n particles in idx.
  void project(double C, const Vec3d* grad, const int* idx, int n, double alpha, double h, double& lambda);

  SoftBodyWorld w_;  // a copy: the simulation does not depend on the caller keeping the world
  XpbdOptions opts_;
  std::vector<Vec3d> x_, x_prev_, v_;
  std::vector<double> lambda_edge_, lambda_vol_, lambda_dev_, lambda_hyd_;
  // The Neo-Hookean multipliers at the end of the previous substep: the direct solve's geometric
  // stiffness in a substep's first iteration, where λ is still 0 (direct.cpp).
  std::vector<double> lambda_dev_prev_, lambda_hyd_prev_;
  // The direct solve's contact multipliers per particle: normal (ground, SDF world) and static
  // friction (ground t1, t2, then SDF world t1, t2).
  std::vector<double> lambda_ground_, lambda_sdf_;
  std::vector<std::array<double, 4>> lambda_stick_;
  std::vector<Vec3d> lambda_attach_;  // per attachment, reset every substep
  // … and between bodies: per (vertex, the body it is inside), reset every substep.
  std::map<std::pair<int, int>, double> lambda_body_;
  std::map<std::pair<int, int>, std::array<double, 2>> lambda_body_stick_;  // their static friction (t1, t2)
  std::shared_ptr<DirectWorkspace> direct_;  // buffers and the symbolic factorization, kept between substeps
  std::vector<int> body_of_;  // body index per particle (friction coefficients)
  // Inversion recovery (xpbd.cpp): a tet whose volume constraint last saw V ≤ 0, and the edges of
  // such tets, which are solved softened in the next substep.
  std::vector<std::array<int, 6>> tet_edges_;
  std::vector<char> tet_inverted_, edge_softened_;
  struct Contact {
    bool active = false;
    Vec3d normal = Vec3d::Zero();
    double depth = 0;  // m, how far the particle was moved out along the normal
    double ground_depth = 0, sdf_depth = 0;  // the same per contact (static friction)
    // The static friction's correction so far, per contact (tangential, m), and whether friction
    // was applied at the position level (the sweeps) or is left to the velocity pass (direct.cpp).
    Vec3d ground_friction = Vec3d::Zero(), sdf_friction = Vec3d::Zero();
    Vec3d sdf_normal = Vec3d::Zero();  // the SDF contact's last normal
    bool friction_at_position = false;
  };
  std::vector<Contact> contact_;
  double sdf_lipschitz_ = 1;  // the SDF world's L: a projection moves by |f| / L
  std::vector<char> touched_;  // 1 for a particle in contact in some substep of the frame
  std::optional<BodyContacts> body_contacts_;  // with two bodies or more
  std::map<std::pair<int, int>, BodyContacts::HeldList> body_held_;  // the substep's contacts per ordered pair
  void body_pass(bool last);
  void direct_edge_pass();
  int contacts_ = 0;
  long long substeps_done_ = 0;  // since the start: the moving pins' time is substeps_done_ · h
  // The direct solve's solves in this frame, and those whose active set did not settle within its
  // cap of passes (the last pass's solution is used).
  int direct_solves_ = 0, direct_capped_ = 0;
  // … and those whose Gauss–Newton step raised the residual of its rows above rounding, with the
  // largest factor (direct.cpp, "Trouble").
  int direct_rising_ = 0;
  double direct_worst_rise_ = 0;
  int direct_failed_ = 0;  // … and those whose matrix the LDLᵀ factorization could not take (x left as it was)
  // The substeps in this frame that the direct solve's trouble sent back to the sweeps (substep()).
  int direct_fallbacks_ = 0;
};

// Registers the `reference` backend of the simulate capability.
void register_simulate_backend(Registry& r);

}  // namespace softmarch::ref
