// softmarch/reference/xpbd/direct.cpp — physics.solver = "direct": every constraint and contact of
// a substep solved together, instead of one at a time (the rest of the loop is xpbd.cpp's).
//
// Why. A Gauss–Seidel sweep moves the particles of one constraint in proportion to their inverse
// masses, so a heavy particle hanging on a light one is held by corrections that go almost wholly
// to the light one: the sweep's fixed point lags by w_light · M_below · g h² (the chain of
// MassRatioMillionChainSettlesAtTheGaussSeidelFixedPoint: 136 m at 10 substeps for a mass ratio of
// 10⁶), and a bunny of alternating 1 t / 1 g particles flattened (282–577 of 1348 tets inverted at
// 10 and 100 substeps). More sweeps or substeps help only by the square of their number. XPBD's
// update is the solution of one linear system for all constraints ([M16] eq. 18 with every
// constraint at once); the sweeps are one way to approximate it, this file solves it.
//
// What. Per iteration, every active constraint j is linearized at the current x (C_j, ∇C_j, and
// its α̃_j exactly as the sweeps would use it, the inversion recovery's softening included), and
//   (J W Jᵀ + α̃) Δλ = b,   b = −C − α̃ λ,   Δx = W Jᵀ Δλ                      ([M16] eq. 18, 17)
// is solved. With rigid edges and volumes a tet mesh has 7 constraints per tet against 3 degrees of
// freedom per particle, so J W Jᵀ is singular (redundant rows). The same update is therefore solved
// in the particles' space, through the identity (Woodbury; substitute Δλ = α̃⁻¹ (b − J Δx)):
//   (M + Jᵀ α̃⁻¹ J) Δx = Jᵀ α̃⁻¹ b,   then   Δλ = α̃⁻¹ (b − J Δx),
// M = diag(m) over the unpinned particles, a 3n × 3n symmetric positive definite matrix with one
// 3×3 block per pair of particles that share a constraint, factorized by sparse Cholesky (Eigen's
// SimplicialLDLT with its AMD ordering). A pinned particle (w = 0) has no unknowns.
//
// Regularization, derived. α̃ = 0 (compliance 0) has no inverse, so each α̃_j is floored at
// δ Σ_k w_k |∇_k C_j|², δ = kDirectRegularization = 1e-9: alone, such a constraint closes the
// fraction 1/(1 + δ) of its linearized error per iteration instead of all of it, a relative error
// of 1e-9 (0.05 nm on a 5 cm edge), below anything the tests resolve. The price is conditioning:
// scaled by M^½ the matrix is I plus at most (constraints per particle)/δ ≈ 4e10 (the coarse
// bunny's busiest vertex is in about 40 constraints), and Cholesky's relative error is about that
// times 1e-16, 4e-6 of a step of g h² (2.7e-5 m at 600 substeps per second); measured with δ = 1e-4
// instead, the alternating-mass bunny kept 61% of edge strain after its landing (1e-9: 1e-5). A
// compliant constraint whose α̃ is above the floor is solved exactly as the sweeps would solve it
// alone.
//
// Contacts. A particle below the ground, or inside the SDF world (f < 0), at the linearization gives
// a row with compliance 0 (floored): C = y − height, ∇C = e_y; or C = f(x)/L, ∇C = ∇f/|∇f| (L the
// tree's Lipschitz bound, as in the sweeps). Its multiplier must push (λ ≥ 0): a contact whose
// accumulated λ would be negative after the solve is dropped and the system solved again; one that
// the solve without it moves back inside (by more than kSlipFraction of its depth) is taken back,
// at most kContactReentries times (an active set, at most kDirectActiveSetPasses passes). A particle
// with no contact row that the solve moves inside by more than kSlipFraction of its own motion is
// given one, the surface linearized where it went in, and the system is solved again: without it
// the projection after the solve pushed such a particle out alone, against the rigid constraints
// that had moved it in, and a bunny landing at a frame 10x too long reached 2.32 times the kinetic
// energy gravity supplies (test TimeStepTenTimesTooLargeStaysBelowGravitysSupply: 0.52 with it).
// Contact and stick rows touch one particle each, so they add nothing to the matrix's pattern.
// Static friction is in the system too. Each contact has two stick rows, its tangential motion over
// the substep C_t = (x − x_prev)·t for two unit tangents t ⊥ n, held at 0 (compliance 0, floored):
// static friction as [M20] §3.5 states it. Coulomb's cone is checked after the solve: where the
// tangential multiplier exceeds the static bound, |λ_t| > μ_s λ_n, the two rows become the most
// static friction can give, a known impulse μ_s λ_n against the direction the sticking force had
// (a term J_cᵀ λ_c on the right-hand side: Δx = W (Jᵀ Δλ + J_cᵀ λ_c) gives
// (M + Jᵀ α̃⁻¹ J) Δx = Jᵀ α̃⁻¹ b + J_cᵀ λ_c), solved again until it agrees with λ_n to
// kFrictionAgreement. A clamped contact that the solve still moves along the surface by more than
// kSlipFraction of its predicted motion slides (one held by its neighbours moves by the stick rows'
// residual only): its rows go, and Coulomb's μ_d acts on it in the velocity pass of xpbd.cpp with
// the depth w λ_n, as with the sweeps. Solved one contact at a time instead, the cone is tested
// against each particle's own share of a load one sweep spreads unevenly, and a block of 8
// particles slid at one iteration below the static angle (docs/xpbd.md).
// The multipliers are α̃⁻¹ (b − J Δx), α̃⁻¹ times a residual of the order δ C formed from terms
// of the order C: Δx is refined first (kRefinements steps of iterative refinement), and even so a
// floored row's λ is accurate to u/δ ≈ 1e-7 relative only (u the unit roundoff), which bounds the
// friction's accuracy (test ParticleOnAnSdfInclineFollowsCoulomb).
//
// After the last iteration the sweeps' collision projection (xpbd.cpp, solve_collisions, without its
// static friction, which is in the system) runs once per particle, so that a particle the solve moved into the ground or the SDF world, or left there
// by the linearization of a curved surface, ends the substep outside, as with the sweeps.
// Body against body (physics.body_contacts) is a row of the same system (vertex contacts only:
// the sweeps' edge contacts, body_contact.cpp, are not rows here; with physics.edge_contacts the
// edges deeper than BodyContacts::deep_edge are pushed after the solve, without friction,
// xpbd.cpp direct_edge_pass): a
// boundary vertex p of one body inside another (found as body_contact.cpp finds it) gives
// C = n·(p − q) ≥ 0, q = Σ β_k x_k on the other body's nearest boundary triangle with n and β held
// at the linearization, ∇_p C = n, ∇_k C = −β_k n, compliance 0 (floored), in the active set as the
// ground's rows, a vertex the solve moves into the other body given a row too. It replaces the
// pass after the sweeps (xpbd.cpp, 3b): that pass after this solve, tried first, blew a bunny on a
// slab up (1.7e125 J within 1.5 s). Static friction between the bodies is in the system as the
// ground's is: two stick rows on the same four particles hold the relative tangential motion of p
// against q over the substep, C_t = t·(Δp − Σ β_k Δx_k), at 0 (μ_s the pair's), with Coulomb's cone
// and the slide test above; a contact gets them only if its predicted relative tangential motion is
// within μ_s of its depth −C (the sweeps' static test: one already sliding moves by v h ≫ μ_s |C|,
// and held at 0 the block at tan θ 0.7 blew up, below). A contact that slides, or has no rows, gets
// body_contact.cpp's dynamic rule once per substep after its last solve, the relative tangential
// motion shortened by μ_d d, d = (w_p + Σ β_k² w_k) λ the normal correction of the row's multiplier
// over the substep (test BlockSlidingOnASlabFollowsCoulomb: held at tan θ 0.4, in Coulomb's
// brackets at 0.7 and 1; before the rows it slid at 0.4 as with μ_d alone). Without the gate the
// cone's clamp took μ_s λ_n from a solve whose normal multiplier the stick rows had bent (the
// block's rigid edges fighting them: λ_n 7.3 against a load of 1e-6) and the block blew up.
// Measured (docs/xpbd.md): a bunny
// 10³ times denser than the slab, the edges 10³ times stiffer so that the static state is the same,
// rests on the slab (test HeavyBunnyRestsOnAStiffSlab); with the edges as compliant as at equal
// densities the slab is crushed and the solve blew up (the sweeps let it through to the ground).
//
// physics.iterations is the number of these Gauss–Newton steps per substep, λ accumulated across
// them as across the sweeps. The Neo-Hookean pair is two rows of the same system.
//
// Attachments between bodies (the scene's "attach", core/xpbd.h Attachment; the sweeps' step 3c)
// are three rows each, one per coordinate c of C = x_p − Σ b_k x_{q_k}: ∇_p C_c = e_c,
// ∇_{q_k} C_c = −b_k e_c, compliance α. They are linear, so the step meets them exactly (to the
// regularization δ when α = 0), and a heavy body hung from a light one by them holds where the
// sweeps' corrections go almost wholly to the light side (test
// XpbdDirect.HeavyTetHungFromALightOneHangsByAlphaMG: mass ratio 10⁶). The tied pairs get no
// body-contact rows (BodyContacts::tied), as in the sweeps.
//
// Geometric stiffness. XPBD's update is a Newton step on M (x − x̃) = ∇Cᵀ λ, C + α̃ λ = 0 that drops
// the term −Σ λ_j ∇²C_j from the matrix ([M16] eq. 11 to 12). For edges and volumes λ is small
// unless loaded; the Neo-Hookean pair is under tension at rest (C_D = ‖F‖ = √3, C_H = −μ/λ', their
// forces cancelling at F = I), so each tet carries large multipliers in every substep, and
// without that term a stiff tet's step overshoots and gains energy (Tournier et al. 2015, "Stable
// constrained dynamics"; docs/xpbd.md: the sweeps from stiffness number 0.65 on, and this solve,
// without it, worse still: 2.9e155 J on the stiff bar). So for the Neo-Hookean rows the matrix is
// (M − Σ λ_j ∇²C_j + Jᵀ α̃⁻¹ J), with the Hessians in position space (neo_hookean_hessian_block),
// λ_j the row's accumulated multiplier, and in a substep's first step, where that is still 0, the
// previous substep's last. It changes the steps, not where they settle (a static state is the
// same solution of C + α̃ λ = 0 and M (x − x̃) = ∇Cᵀ λ; the bar's sag: −0.025% at 10 and 40
// substeps, test NeoHookeanBarSagMatchesElasticity), and it made the stiff runs dissipative (test
// StiffNeoHookeanDoesNotGainEnergy: the bar at stiffness number 3.3 −0.021 J, the bunny at 3.3
// −0.27 J; measured by hand, the bunny at 1e7 Pa, s 33, −0.27 J, and at 3e7 Pa, s 98, total
// energy falling in each of 120 frames). ∇²C_H is indefinite, so the matrix can be too: LDLᵀ
// takes that, and a zero pivot is reported by trouble(). Added for edges and volumes too it made
// the crushed slab worse (docs/xpbd.md), so it is not.
//
// Trouble, reported by trouble(), and the substep in which it happens solved again from its
// prediction by the Gauss–Seidel sweeps (xpbd.cpp, substep()): the sweeps stay finite where the
// rows cannot all hold (a rigid block pinned inside the ground: the solve went non-finite within 5
// frames; test PinnedBlockStartedInTheGroundFallsBackToTheSweeps), at the sweeps' own lag there. (1)
// The active set at its cap of passes. (2) A
// zero pivot in the factorization (the solve then moves nothing). (3) A step outside the range of
// its linearization. The step solves the linear model of every row it keeps,
// C + J Δx + α̃ (λ + Δλ) = 0, exactly, so what the rows' residual r = Σ (C + α̃ λ)²/α̃ (the
// weights of the incremental potential, J s²) holds after the step, with C evaluated again at
// x + Δx, is the model's neglected second-order term alone; inside the linearization's range it is
// smaller than r before the step (Newton's contraction). A step after which r is larger, and larger
// than its rounding Σ (u · T_j)²/α̃_j (u the unit roundoff, T_j the sum of the magnitudes the row's
// residual is formed from, |α̃_j λ_j| + Σ_k |∇_k C_j| |x_k|), is counted. Measured, every solve of
// the other tests of tests/reference/xpbd_direct_test.cpp: r falls in each by 0.31 at most (the
// frame 10x too long), except one at rounding level (the alternating-mass bunny, 1.29 times from
// 4.8e-20, 0.003 of its rounding bound); the crushed slab (test
// CrushedSlabReportsTheBadStepAndFallsBackToTheSweeps): 5.6e3 and 6.9e4 times in the last two
// solves of frame 4, the frame its kinetic energy jumped from 2.15e4 J to 7.6e10 J, one frame before
// its active set reached the cap, when the steps were kept; solved again by the sweeps, that frame
// ends at 3.73e4 J (the sweeps alone: 3.70e4 J).
#include <Eigen/SparseCholesky>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>

#include "reference/sdf/sdf.h"
#include "reference/xpbd/xpbd.h"

namespace softmarch::ref {

namespace {

constexpr double kDirectRegularization = 1e-9;
constexpr int kDirectActiveSetPasses = 30;
constexpr double kSlipFraction = 1e-2;
constexpr double kFrictionAgreement = 1e-3;
constexpr int kContactReentries = 2;
constexpr int kRefinements = 2;

enum class RowKind { Constraint, Contact, Stick, Body };

struct Row {
  int n = 0;
  int idx[5] = {0, 0, 0, 0, 0};  // at most 5: an attachment's particle and the 4 corners it is tied to
  Vec3d g[5];
  double C = 0, alpha_tilde = 0;
  double* lambda = nullptr;  // the multiplier this row accumulates over the substep's iterations
  RowKind kind = RowKind::Constraint;
  // A Constraint row's source, to evaluate C again after the step (the merit test below): edge e
  // (what 0), tet t's volume (1), its deviatoric (2) or hydrostatic (3) Neo-Hookean row, or
  // coordinate c of attachment j's vector constraint (4 + c).
  int src = -1, what = 0;
  int normal_row = -1;  // a Stick row: its contact's row
  double mu_s = 0;      // a Stick row: the static friction coefficient it is held to
  int stick_row = -1;   // a Body row: the first of its two Stick rows (−1: none, μ_s = 0)
  int body = -1;        // a Body row: its contact, body_found[body]
  double* depth = nullptr;  // a Contact row: the contact record's per-contact depth (static friction)
  bool active = true;
  bool fixed = false;        // a Stick row outside the cone: its multiplier is fixed_lambda
  bool sliding = false;
  int dropped = 0;           // a Contact row: how many times the active set let it go      // … and the solve moves it: μ_d instead of μ_s
  double fixed_lambda = 0;
  Vec2d slide = Vec2d::Zero();  // the unit direction of the sticking force when the cone broke
  double dlambda = 0;
  bool solved = false;  // active in the pass's solve, so dlambda is that solve's
};

}  // namespace

// What is kept from one call to the next: buffers, and the symbolic factorization of a pattern.
struct DirectWorkspace {
  std::vector<Eigen::Triplet<double>> trip;
  Eigen::SparseMatrix<double> A0, A;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower> ldlt;
  std::vector<int> outer, inner;  // the pattern ldlt was analyzed for
};

// One block of a Neo-Hookean row's Hessian in position space, ∇²_{x_k x_l} C for the tet's corners k
// and l (the header's "Geometric stiffness"): with β_k the rows of D_m⁻¹ (k = 1..3) and
// β_0 = −Σ β_k, ∂F/∂x_k = e_c β_kᵀ, so for C_D = ‖F‖ (Hessian (I − f̂ f̂ᵀ)/‖F‖ in F)
//   ((β_k·β_l) I − (F̂ β_k)(F̂ β_l)ᵀ) / ‖F‖,   F̂ = F/‖F‖,
// and for C_H = det F − γ (∂² det F/∂F_cb ∂F_db' = ε_cde ε_bb'f F_ef)
//   −[F (β_k × β_l)]×   (the cross-product matrix of that vector, negated).
namespace {
Mat3d neo_hookean_hessian_block(const Mat3d& F, const Vec3d* beta, int k, int l, bool deviatoric) {
  if (deviatoric) {
    const double norm = F.norm();
    const Vec3d a = F * beta[k] / norm, b = F * beta[l] / norm;
    return (beta[k].dot(beta[l]) * Mat3d::Identity() - a * b.transpose()) / norm;
  }
  const Vec3d u = F * beta[k].cross(beta[l]);
  Mat3d cross;
  cross << 0, -u.z(), u.y(), u.z(), 0, -u.x(), -u.y(), u.x(), 0;
  return -cross;
}
}  // namespace

void ReferenceSimulation::solve_direct(double h, bool first, bool last) {
  const std::size_t n = x_.size();
  const double h2 = h * h;
  std::vector<Row> rows;
  rows.reserve(w_.edges.size() + 2 * w_.tets.size() + 3 * n);
  // One row per active constraint; a row whose particles are all pinned has nothing to move.
  auto add = [&](double C, const Vec3d* g, const int* idx, int k, double alpha_tilde, double* lambda, RowKind kind) {
    Row r;
    r.n = k;
    double denom = 0;
    for (int a = 0; a < k; ++a) {
      r.idx[a] = idx[a];
      r.g[a] = g[a];
      denom += w_.inv_mass[static_cast<std::size_t>(idx[a])] * g[a].squaredNorm();
    }
    if (!(denom > 0)) return -1;
    r.C = C;
    r.alpha_tilde = std::max(alpha_tilde, kDirectRegularization * denom);
    r.lambda = lambda;
    r.kind = kind;
    rows.push_back(r);
    return static_cast<int>(rows.size()) - 1;
  };

  auto source = [&](int r, std::size_t src, int what) {
    if (r < 0) return;
    rows[static_cast<std::size_t>(r)].src = static_cast<int>(src);
    rows[static_cast<std::size_t>(r)].what = what;
  };
  // Distance constraints (the same C, ∇C and α as solve_distance, the inversion recovery included).
  for (std::size_t e = 0; e < w_.edges.size(); ++e) {
    if (w_.edge_compliance[e] < 0) continue;
    const int a = w_.edges[e][0], b = w_.edges[e][1];
    const Vec3d d = x_[static_cast<std::size_t>(a)] - x_[static_cast<std::size_t>(b)];
    const double l = d.norm();
    if (!(l > 1e-12 * w_.edge_rest[e])) continue;  // coincident particles: no direction this iteration
    const Vec3d g[2] = {d / l, -d / l};
    const int idx[2] = {a, b};
    source(add(l - w_.edge_rest[e], g, idx, 2, edge_compliance(e, h) / h2, &lambda_edge_[e], RowKind::Constraint), e, 0);
  }
  // Tets: the volume constraint, or the Neo-Hookean pair as two rows.
  for (std::size_t t = 0; t < w_.tets.size(); ++t) {
    const auto& q = w_.tets[t];
    if (w_.nh_mu[t] > 0) {
      double CD, CH;
      Vec3d gD[4], gH[4];
      if (!neo_hookean_gradients(t, CD, CH, gD, gH)) continue;
      const double V0 = w_.tet_rest_volume[t];
      source(add(CD, gD, q.data(), 4, 1.0 / (w_.nh_mu[t] * V0 * h2), &lambda_dev_[t], RowKind::Constraint), t, 2);
      source(add(CH, gH, q.data(), 4, 1.0 / (w_.nh_lambda[t] * V0 * h2), &lambda_hyd_[t], RowKind::Constraint), t, 3);
    } else if (w_.volume_compliance[t] >= 0) {
      Vec3d g[4];
      const double V = volume_gradients(t, g);
      tet_inverted_[t] = V <= 0;
      source(add(V - w_.tet_rest_volume[t], g, q.data(), 4, w_.volume_compliance[t] / h2, &lambda_vol_[t], RowKind::Constraint),
             t, 1);
    }
  }
  // Attachments between bodies (the sweeps' step 3c): the vector constraint C = x_p − Σ b_k x_{q_k}
  // as three rows, one a coordinate c, ∇_p C_c = e_c, ∇_{q_k} C_c = −b_k e_c, compliance α (m/N).
  for (std::size_t j = 0; j < w_.attachments.size(); ++j) {
    const Attachment& a = w_.attachments[j];
    const Vec3d C = x_[static_cast<std::size_t>(a.particle)] - attachment_point(a, x_);
    const int idx[5] = {a.particle, a.corner[0], a.corner[1], a.corner[2], a.corner[3]};
    for (int c = 0; c < 3; ++c) {
      Vec3d g[5];
      g[0] = Vec3d::Unit(c);
      for (std::size_t k = 0; k < 4; ++k) g[k + 1] = -a.weight[k] * Vec3d::Unit(c);
      source(add(C[c], g, idx, 5, a.compliance / h2, lambda_attach_[j].data() + c, RowKind::Constraint), j, 4 + c);
    }
  }
  // Contacts at the linearization, each with its static friction rows. A contact is a row C + n·Δx
  // ≥ 0 on one particle; has_row tells which particles have one (ground: bit 1, SDF world: bit 2),
  // so that a particle the solve moves inside is given one in the active set below.
  std::vector<unsigned char> has_row(n, 0);
  auto add_contact = [&](std::size_t i, double C, const Vec3d& nrm, double* lambda, double Contact::*own,
                         double* stick) {
    const int b = body_of_[i];
    const double mu_s = b >= 0 ? w_.bodies[static_cast<std::size_t>(b)].static_friction : 0.0;
    const int idx[1] = {static_cast<int>(i)};
    const int r = add(C, &nrm, idx, 1, 0.0, lambda, RowKind::Contact);
    if (r < 0) return;
    rows[static_cast<std::size_t>(r)].depth = &(contact_[i].*own);
    if (!(mu_s > 0)) return;
    const Vec3d t1 = nrm.unitOrthogonal(), t2 = nrm.cross(t1);
    const Vec3d dp = x_[i] - x_prev_[i];
    const Vec3d t[2] = {t1, t2};
    for (int k = 0; k < 2; ++k) {
      const int s = add(dp.dot(t[k]), &t[k], idx, 1, 0.0, &stick[k], RowKind::Stick);
      rows[static_cast<std::size_t>(s)].normal_row = r;
      rows[static_cast<std::size_t>(s)].mu_s = mu_s;
    }
  };
  auto add_ground = [&](std::size_t i, double C) {
    has_row[i] |= 1;
    add_contact(i, C, Vec3d::UnitY(), &lambda_ground_[i], &Contact::ground_depth, &lambda_stick_[i][0]);
  };
  auto add_sdf = [&](std::size_t i, double C, const Vec3d& nrm) {
    has_row[i] |= 2;
    add_contact(i, C, nrm, &lambda_sdf_[i], &Contact::sdf_depth, &lambda_stick_[i][2]);
  };
  for (std::size_t i = 0; i < n; ++i) {
    if (w_.inv_mass[i] == 0) continue;
    if (w_.physics.ground_height && x_[i].y() < *w_.physics.ground_height)
      add_ground(i, x_[i].y() - *w_.physics.ground_height);
    if (w_.sdf) {
      const SdfSample s = evaluate_with_gradient(*w_.sdf, x_[i]);
      const double gn = s.gradient.norm();
      if (s.distance < 0 && gn > 0) add_sdf(i, s.distance / sdf_lipschitz_, s.gradient / gn);
    }
  }

  // Body against body: a vertex p inside another body, C = n·(p − q) ≥ 0 with q = Σ β_k x_k on the
  // other body's nearest boundary triangle (body_contact.cpp), ∇_p C = n, ∇_k C = −β_k n.
  std::set<std::pair<int, int>> body_row;  // (vertex, body it is inside) that have a row
  std::vector<std::pair<BodyContacts::Found, int>> body_found;  // each Body row's contact, and the body p is inside
  auto body_gradient = [](const BodyContacts::Found& f, int* idx, Vec3d* g) {
    idx[0] = f.p;
    g[0] = f.n;
    for (int k = 0; k < 3; ++k) {
      idx[k + 1] = f.tri[static_cast<std::size_t>(k)];
      g[k + 1] = -f.beta[k] * f.n;
    }
  };
  auto add_body_row = [&](const BodyContacts::Found& f, int other, double C) {
    body_row.insert({f.p, other});
    int idx[4];
    Vec3d g[4];
    body_gradient(f, idx, g);
    const int r = add(C, g, idx, 4, 0.0, &lambda_body_[{f.p, other}], RowKind::Body);
    if (r < 0) return;
    rows[static_cast<std::size_t>(r)].body = static_cast<int>(body_found.size());
    body_found.emplace_back(f, other);
    // Static friction between the bodies, as the ground's: the relative tangential motion of p
    // against q over the substep, C_t = t·(Δp − Σ β_k Δx_k) with Δ = x − x_prev, held at 0 by two
    // rows on the same four particles (so in the body row's pattern), μ_s the pair's.
    const double mu_s = body_contacts_->friction(body_of_[static_cast<std::size_t>(f.p)], other)[0];
    if (!(mu_s > 0)) return;
    Vec3d rel = x_[static_cast<std::size_t>(f.p)] - x_prev_[static_cast<std::size_t>(f.p)];
    for (int k = 0; k < 3; ++k) {
      const auto j = static_cast<std::size_t>(f.tri[static_cast<std::size_t>(k)]);
      rel -= f.beta[k] * (x_[j] - x_prev_[j]);
    }
    // Only a contact that could stick gets the rows: its predicted relative tangential motion within
    // μ_s of its depth −C (the sweeps' static test, body_contact.cpp). One sliding already moves by
    // v h ≫ μ_s |C| a substep; held at 0 it would need a tangential multiplier far outside the cone,
    // and the normal multiplier of that solve, bent by the block's rigid edges fighting the stick
    // rows, clamped the friction to 10⁶ times the load (the block at tan θ 0.7 blew up).
    if (!((rel - rel.dot(f.n) * f.n).norm() <= mu_s * -C)) return;
    const Vec3d t1 = f.n.unitOrthogonal(), t2 = f.n.cross(t1);
    const Vec3d t[2] = {t1, t2};
    std::array<double, 2>& stick = lambda_body_stick_[{f.p, other}];
    for (int k = 0; k < 2; ++k) {
      Vec3d gt[4];
      gt[0] = t[k];
      for (int c = 0; c < 3; ++c) gt[c + 1] = -f.beta[c] * t[k];
      const int st = add(rel.dot(t[k]), gt, idx, 4, 0.0, &stick[static_cast<std::size_t>(k)], RowKind::Stick);
      if (st < 0) return;  // (not reached: the same particles and weights as the body row)
      rows[static_cast<std::size_t>(st)].normal_row = r;
      rows[static_cast<std::size_t>(st)].mu_s = mu_s;
      if (k == 0) rows[static_cast<std::size_t>(r)].stick_row = st;
    }
  };
  auto each_pair = [&](const std::vector<Vec3d>& at, auto&& fn) {
    if (!body_contacts_) return;
    const int nb = body_contacts_->bodies();
    std::vector<Aabb> boxes;
    for (int b = 0; b < nb; ++b) boxes.push_back(body_contacts_->box(b, at.data()));
    for (int a = 0; a < nb; ++a)
      for (int b = 0; b < nb; ++b) {
        const Aabb& ba = boxes[static_cast<std::size_t>(a)];
        const Aabb& bb = boxes[static_cast<std::size_t>(b)];
        if (a == b || body_contacts_->tied(a, b) || Aabb::intersect(ba, bb).empty()) continue;  // tied: no contacts
        for (const BodyContacts::Found& f : body_contacts_->find(a, b, ba, bb, at.data())) fn(f, b);
      }
  };
  each_pair(x_, [&](const BodyContacts::Found& f, int other) { add_body_row(f, other, f.C); });

  // Unknowns: three per unpinned particle.
  std::vector<int> dof(n, -1);
  int m = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (w_.inv_mass[i] > 0) dof[i] = 3 * m++;
  if (m == 0) return;
  // The constraints' part of the matrix and right-hand side is the same in every pass of the active
  // set; contacts and their stick rows touch one particle each, so only the 3×3 diagonal blocks
  // (present in the pattern from the start, so that one symbolic analysis serves every pass).
  if (!direct_) direct_ = std::make_shared<DirectWorkspace>();
  DirectWorkspace& ws = *direct_;
  // A row's blocks g_c g_aᵀ / α̃ in the lower triangle (row ≥ column: all SimplicialLDLT reads).
  auto each_block = [&](const Row& r, auto&& fn) {
    const double inv_at = 1.0 / r.alpha_tilde;
    for (int a = 0; a < r.n; ++a) {
      const int da = dof[static_cast<std::size_t>(r.idx[a])];
      if (da < 0) continue;
      for (int c = 0; c < r.n; ++c) {
        const int dc = dof[static_cast<std::size_t>(r.idx[c])];
        if (dc < da) continue;
        const Mat3d blk = r.g[c] * r.g[a].transpose() * inv_at;  // rows of particle c, columns of a
        for (int p = 0; p < 3; ++p)
          for (int q = 0; q < 3; ++q)
            if (dc + p >= da + q) fn(dc + p, da + q, blk(p, q));
      }
    }
  };
  auto add_rhs = [&](const Row& r, Eigen::VectorXd& rhs, double b) {
    for (int a = 0; a < r.n; ++a) {
      const int da = dof[static_cast<std::size_t>(r.idx[a])];
      if (da >= 0) rhs.segment<3>(da) += r.g[a] * b;
    }
  };
  Eigen::VectorXd rhs0 = Eigen::VectorXd::Zero(3 * m);
  for (const Row& r : rows)
    if (r.kind == RowKind::Constraint) add_rhs(r, rhs0, (-r.C - r.alpha_tilde * *r.lambda) / r.alpha_tilde);
  // The matrix of the constraints, with the pattern (zeros) of the body-contact rows, which the
  // passes switch on and off; built again when the active set adds a body-contact row.
  auto& ldlt = ws.ldlt;
  Eigen::SparseMatrix<double>& A0 = ws.A0;
  auto build_A0 = [&] {
    std::vector<Eigen::Triplet<double>>& trip = ws.trip;
    trip.clear();
    for (std::size_t i = 0; i < n; ++i)
      if (dof[i] >= 0)
        for (int p = 0; p < 3; ++p)
          for (int q = 0; q <= p; ++q) trip.emplace_back(dof[i] + p, dof[i] + q, p == q ? 1.0 / w_.inv_mass[i] : 0.0);
    for (const Row& r : rows) {
      if (r.kind == RowKind::Constraint)
        each_block(r, [&](int i, int j, double v) { trip.emplace_back(i, j, v); });
      else if (r.kind == RowKind::Body)
        each_block(r, [&](int i, int j, double) { trip.emplace_back(i, j, 0.0); });
      if (r.kind != RowKind::Constraint || (r.what != 2 && r.what != 3)) continue;
      // The Neo-Hookean row's geometric stiffness −λ ∇²C (the header), λ the row's multiplier: the
      // previous substep's last in the substep's first iteration, where it is still 0.
      const auto t = static_cast<std::size_t>(r.src);
      const bool deviatoric = r.what == 2;
      const double lam = first ? (deviatoric ? lambda_dev_prev_[t] : lambda_hyd_prev_[t]) : *r.lambda;
      if (lam == 0) continue;
      const Mat3d& Dm_inv = w_.tet_inv_rest[t];
      const auto& q = w_.tets[t];
      const Mat3d F = tet_shape_matrix(x_[static_cast<std::size_t>(q[0])], x_[static_cast<std::size_t>(q[1])],
                                       x_[static_cast<std::size_t>(q[2])], x_[static_cast<std::size_t>(q[3])]) *
                      Dm_inv;
      if (deviatoric && !(F.norm() > 0)) continue;
      Vec3d beta[4];
      for (int k = 1; k < 4; ++k) beta[k] = Dm_inv.row(k - 1).transpose();
      beta[0] = -(beta[1] + beta[2] + beta[3]);
      for (int k = 0; k < 4; ++k) {
        const int dk = dof[static_cast<std::size_t>(q[static_cast<std::size_t>(k)])];
        for (int l = 0; l < 4; ++l) {
          const int dl = dof[static_cast<std::size_t>(q[static_cast<std::size_t>(l)])];
          if (dk < 0 || dl < 0 || dk < dl) continue;  // the lower triangle: rows of corner k, columns of l
          const Mat3d B = -lam * neo_hookean_hessian_block(F, beta, k, l, deviatoric);
          for (int p = 0; p < 3; ++p)
            for (int c = 0; c < 3; ++c)
              if (dk + p >= dl + c) trip.emplace_back(dk + p, dl + c, B(p, c));
        }
      }
    }
    A0.resize(3 * m, 3 * m);
    A0.setFromTriplets(trip.begin(), trip.end());
    A0.makeCompressed();
    // The symbolic factorization (AMD ordering, elimination tree) is kept while the pattern is the
    // same, which it is from substep to substep unless a constraint was skipped or bodies touch.
    const std::vector<int> outer(A0.outerIndexPtr(), A0.outerIndexPtr() + A0.outerSize() + 1);
    const std::vector<int> inner(A0.innerIndexPtr(), A0.innerIndexPtr() + A0.nonZeros());
    if (outer != ws.outer || inner != ws.inner) {
      ldlt.analyzePattern(A0);
      ws.outer = outer;
      ws.inner = inner;
    }
  };
  build_A0();
  Eigen::VectorXd dx;
  bool settled = false;
  ++direct_solves_;
  for (int pass = 0; pass < kDirectActiveSetPasses; ++pass) {
    Eigen::SparseMatrix<double>& A = ws.A;
    A = A0;
    Eigen::VectorXd rhs = rhs0;
    for (const Row& r : rows) {
      if (r.kind == RowKind::Constraint) continue;
      if (r.kind == RowKind::Body) {
        if (!r.active) continue;
        add_rhs(r, rhs, (-r.C - r.alpha_tilde * *r.lambda) / r.alpha_tilde);
        each_block(r, [&](int i, int j, double v) { A.coeffRef(i, j) += v; });
        continue;
      }
      if (r.n > 1) {  // a body contact's stick row: the body row's particles, so its pattern
        if (r.fixed) add_rhs(r, rhs, r.fixed_lambda - *r.lambda);
        else if (r.active) {
          add_rhs(r, rhs, (-r.C - r.alpha_tilde * *r.lambda) / r.alpha_tilde);
          each_block(r, [&](int i, int j, double v) { A.coeffRef(i, j) += v; });
        }
        continue;
      }
      const int da = dof[static_cast<std::size_t>(r.idx[0])];
      if (r.fixed) {  // a sliding contact's friction: a known impulse, Jᵀ Δλ on the right-hand side
        rhs.segment<3>(da) += r.g[0] * (r.fixed_lambda - *r.lambda);
        continue;
      }
      if (!r.active) continue;
      const double inv_at = 1.0 / r.alpha_tilde;
      rhs.segment<3>(da) += r.g[0] * ((-r.C - r.alpha_tilde * *r.lambda) * inv_at);
      for (int p = 0; p < 3; ++p)
        for (int q = 0; q <= p; ++q) A.coeffRef(da + p, da + q) += r.g[0][p] * r.g[0][q] * inv_at;
    }
    ldlt.factorize(A);
    if (ldlt.info() != Eigen::Success) {  // a zero pivot (the geometric stiffness can make the matrix indefinite)
      ++direct_failed_;                    // reported by trouble(); x is left for the projection
      return;
    }
    dx = ldlt.solve(rhs);
    // Iterative refinement (kRefinements steps): the multipliers below are α̃⁻¹ times the small
    // residual b − J Δx, so Δx must be accurate to far better than Cholesky's cond · ε alone gives.
    for (int k = 0; k < kRefinements; ++k) {
      const Eigen::VectorXd r = rhs - A.selfadjointView<Eigen::Lower>() * dx;
      dx += ldlt.solve(r);
    }
    // Multipliers, then the active set: contacts that pull, stick rows outside Coulomb's cone.
    for (Row& r : rows) {
      r.solved = false;
      if (r.fixed) {
        r.dlambda = r.fixed_lambda - *r.lambda;
        continue;
      }
      if (!r.active) continue;
      r.solved = true;
      double Jdx = 0;
      for (int a = 0; a < r.n; ++a) {
        const int da = dof[static_cast<std::size_t>(r.idx[a])];
        if (da >= 0) Jdx += r.g[a].dot(dx.segment<3>(da));
      }
      r.dlambda = (-r.C - r.alpha_tilde * *r.lambda - Jdx) / r.alpha_tilde;
    }
    bool changed = false;
    // Particles the solve moved inside without a row get one (the header says why): the surface
    // linearized where it went in, C = c(x + Δx) − n·Δx with n the normal there (exact for the ground).
    for (std::size_t i = 0; i < n; ++i) {
      if (dof[i] < 0 || has_row[i] == 3) continue;
      const Vec3d step = dx.segment<3>(dof[i]);
      const Vec3d to = x_[i] + step;
      const double slack = kSlipFraction * step.norm();
      if (!(has_row[i] & 1) && w_.physics.ground_height && to.y() < *w_.physics.ground_height - slack) {
        add_ground(i, to.y() - *w_.physics.ground_height - step.y());
        changed = true;
      }
      if (!(has_row[i] & 2) && w_.sdf) {
        const SdfSample s = evaluate_with_gradient(*w_.sdf, to);
        const double gn = s.gradient.norm();
        if (s.distance / sdf_lipschitz_ < -slack && gn > 0) {
          const Vec3d nrm = s.gradient / gn;
          add_sdf(i, s.distance / sdf_lipschitz_ - nrm.dot(step), nrm);
          changed = true;
        }
      }
    }
    if (body_contacts_) {
      std::vector<Vec3d> to = x_;
      for (std::size_t i = 0; i < n; ++i)
        if (dof[i] >= 0) to[i] += dx.segment<3>(dof[i]);
      bool added = false;
      each_pair(to, [&](const BodyContacts::Found& f, int other) {
        if (body_row.count({f.p, other})) return;
        double step2 = 0, moved_along = 0;  // |Δx_p|², and ∇C·Δx at the linearization
        int idx[4];
        Vec3d g[4];
        body_gradient(f, idx, g);
        for (int k = 0; k < 4; ++k) {
          const int d = dof[static_cast<std::size_t>(idx[k])];
          if (d < 0) continue;
          moved_along += g[k].dot(dx.segment<3>(d));
          if (k == 0) step2 = dx.segment<3>(d).squaredNorm();
        }
        if (!(f.C < -kSlipFraction * std::sqrt(step2))) return;
        add_body_row(f, other, f.C - moved_along);
        added = true;
      });
      if (added) {
        build_A0();
        changed = true;
      }
    }
    for (Row& r : rows) {
      if (r.kind != RowKind::Contact && r.kind != RowKind::Body) continue;
      if (r.active && *r.lambda + r.dlambda < 0) {
        r.active = false;
        ++r.dropped;
        changed = true;
      } else if (!r.active && r.dropped < kContactReentries) {
        // Dropped, but the solve without it moved the particle back in: the contact is needed.
        double Jdx = 0;
        for (int a = 0; a < r.n; ++a) {
          const int da = dof[static_cast<std::size_t>(r.idx[a])];
          if (da >= 0) Jdx += r.g[a].dot(dx.segment<3>(da));
        }
        if (r.C + Jdx < kSlipFraction * r.C) {
          r.active = true;
          changed = true;
        }
      }
    }
    for (std::size_t k = 0; k < rows.size(); ++k) {
      Row& r = rows[k];
      if (r.kind != RowKind::Stick) continue;
      Row& r2 = rows[k + 1];  // both tangents of a contact are consecutive rows: the pair at its first
      ++k;
      const Row& nr = rows[static_cast<std::size_t>(r.normal_row)];
      // λ_n from this pass's solve (a row the active set has just let in again has no fresh Δλ)
      const double ln = nr.active && nr.solved ? std::max(0.0, *nr.lambda + nr.dlambda) : 0.0;
      const Vec2d lt(*r.lambda + r.dlambda, *r2.lambda + r2.dlambda);
      if (r.active) {
        if (lt.norm() <= r.mu_s * ln) continue;
        // Outside the static cone: the most static friction can give, μ_s λ_n against the direction
        // the sticking force had, becomes a known impulse (updated as λ_n changes).
        r.active = r2.active = false;
        r.fixed = r2.fixed = true;
        r.slide = r2.slide = lt.norm() > 0 ? Vec2d(lt / lt.norm()) : Vec2d(0, 0);
        changed = true;
      }
      if (!r.fixed) continue;
      // A clamped contact that the solve still moves along the ground slides: Coulomb's μ_d from
      // then on. One held by the contacts around it moves by the stick rows' residual only (δ of its
      // predicted motion |C_t|), so kSlipFraction = 1e-2 of |C_t| tells them apart.
      auto J_dx = [&](const Row& q) {
        double s = 0;
        for (int a = 0; a < q.n; ++a) {
          const int d = dof[static_cast<std::size_t>(q.idx[a])];
          if (d >= 0) s += q.g[a].dot(dx.segment<3>(d));
        }
        return s;
      };
      const double moved = std::hypot(r.C + J_dx(r), r2.C + J_dx(r2));
      if (moved > kSlipFraction * std::hypot(r.C, r2.C)) {
        // Sliding: the rows go, and Coulomb's μ_d acts in the velocity pass (xpbd.cpp), on the depth
        // w λ_n of this contact's normal impulse (and the pass's restitution).
        r.fixed = r2.fixed = false;
        r.sliding = r2.sliding = true;
        changed = true;
        continue;
      }
      const double f1 = r.mu_s * ln * r.slide.x();
      const double f2 = r.mu_s * ln * r.slide.y();
      // The friction moves λ_n, λ_n the friction: solved again until they agree to kFrictionAgreement.
      if (std::hypot(f1 - r.fixed_lambda, f2 - r2.fixed_lambda) > kFrictionAgreement * std::hypot(f1, f2)) changed = true;
      r.fixed_lambda = f1;
      r2.fixed_lambda = f2;
    }
    if (!changed) {
      settled = true;
      break;
    }
  }
  if (!settled) ++direct_capped_;  // reported by trouble(), below
  if (dx.size() == 0) return;
  // Apply: positions, multipliers, and the contact records the velocity pass and the projection read.
  for (std::size_t i = 0; i < n; ++i)
    if (dof[i] >= 0) x_[i] += dx.segment<3>(dof[i]);
  // The step's check (the header's "Trouble"): the residual of the rows it solved, before and after.
  {
    double before = 0, after = 0, rounding = 0;
    for (const Row& r : rows) {
      if (!r.active) continue;
      double C1 = r.C;  // C at x + Δx: evaluated again for a constraint, the row's own linear C + J Δx otherwise
      if (r.kind == RowKind::Constraint) {
        const auto t = static_cast<std::size_t>(r.src);
        if (r.what == 0) {
          C1 = (x_[static_cast<std::size_t>(w_.edges[t][0])] - x_[static_cast<std::size_t>(w_.edges[t][1])]).norm() -
               w_.edge_rest[t];
        } else if (r.what == 1) {
          Vec3d g[4];
          C1 = volume_gradients(t, g) - w_.tet_rest_volume[t];
        } else if (r.what >= 4) {
          const Attachment& a = w_.attachments[t];
          C1 = (x_[static_cast<std::size_t>(a.particle)] - attachment_point(a, x_))[r.what - 4];
        } else {
          double CD = 0, CH = 0;
          Vec3d gD[4], gH[4];
          if (neo_hookean_gradients(t, CD, CH, gD, gH)) C1 = r.what == 2 ? CD : CH;
        }
      } else {
        for (int a = 0; a < r.n; ++a) {
          const int da = dof[static_cast<std::size_t>(r.idx[a])];
          if (da >= 0) C1 += r.g[a].dot(dx.segment<3>(da));
        }
      }
      const double lambda1 = *r.lambda + r.dlambda;
      const double e0 = r.C + r.alpha_tilde * *r.lambda, e1 = C1 + r.alpha_tilde * lambda1;
      before += e0 * e0 / r.alpha_tilde;
      after += e1 * e1 / r.alpha_tilde;
      double terms = std::abs(r.alpha_tilde * lambda1);  // the magnitudes e1 is formed from
      for (int a = 0; a < r.n; ++a) terms += r.g[a].norm() * x_[static_cast<std::size_t>(r.idx[a])].norm();
      const double u = std::numeric_limits<double>::epsilon() * terms;
      rounding += u * u / r.alpha_tilde;
    }
    if (after > before && after > rounding) {
      ++direct_rising_;
      direct_worst_rise_ = std::max(direct_worst_rise_, before > 0 ? after / before : kInf);
    }
  }
  for (const Row& r : rows) {
    if (!r.active && !r.fixed) continue;
    *r.lambda += r.dlambda;
    if (r.kind == RowKind::Body)
      for (int a = 0; a < r.n; ++a) touched_[static_cast<std::size_t>(r.idx[a])] = 1;
    if (r.kind == RowKind::Body && last && *r.lambda > 0) {
      // The pair's friction, once per substep after its last solve, on the normal correction the
      // substep's multiplier gives: depth (w_p + Σ β_k² w_k) λ, the push alone would be −C.
      const auto& [f, other] = body_found[static_cast<std::size_t>(r.body)];
      const auto [mu_s, mu_d] = body_contacts_->friction(body_of_[static_cast<std::size_t>(f.p)], other);
      // Its static friction was in the system (stick rows, held or clamped to Coulomb's cone); a
      // contact whose rows let it slide, or that has none, gets μ_d at the position level.
      const bool held = r.stick_row >= 0 && !rows[static_cast<std::size_t>(r.stick_row)].sliding;
      if (!held && mu_d > 0) {
        double W = 0;
        for (int a = 0; a < r.n; ++a) W += w_.inv_mass[static_cast<std::size_t>(r.idx[a])] * r.g[a].squaredNorm();
        BodyContacts::apply_friction(f, W * *r.lambda, 0.0, mu_d, x_.data(), x_prev_.data(), w_.inv_mass.data());
      }
    }
    if (r.kind != RowKind::Contact) continue;
    const auto i = static_cast<std::size_t>(r.idx[0]);
    const double d = w_.inv_mass[i] * r.dlambda;  // the depth of the normal impulse, m
    Contact& c = contact_[i];
    c.active = true;
    c.normal = r.g[0];
    c.depth += d;
    *r.depth += d;
  }
}

std::string ReferenceSimulation::trouble() const {
  std::string out;
  if (direct_rising_ > 0) {
    char ratio[32];
    std::snprintf(ratio, sizeof ratio, "%.3g", direct_worst_rise_);
    out = "physics.solver direct: a Gauss-Newton step raised the residual sum (C + alpha~ lambda)^2 / alpha~ of its rows "
          "(" + std::string(ratio) + " times at worst) in " + std::to_string(direct_rising_) + " of the frame's " +
          std::to_string(direct_solves_) + " solves: the linearization is out of its range there";
  }
  if (direct_failed_ > 0)
    out += (out.empty() ? "physics.solver direct: " : "; ") + std::string("the LDL^T factorization failed in ") +
           std::to_string(direct_failed_) + " of the frame's " + std::to_string(direct_solves_) +
           " solves (those solves moved nothing)";
  if (direct_capped_ > 0)
    out += (out.empty() ? "physics.solver direct: " : "; ") + std::string("the contact active set did not settle within ") +
           std::to_string(kDirectActiveSetPasses) + " passes in " + std::to_string(direct_capped_) + " of the frame's " +
           std::to_string(direct_solves_) + " solves (those solves went on with their last pass)";
  if (direct_fallbacks_ > 0)
    out += "; " + std::to_string(direct_fallbacks_) + " of the frame's " + std::to_string(w_.physics.substeps) +
           " substeps were solved again from their prediction by the Gauss-Seidel sweeps";
  return out;
}

}  // namespace softmarch::ref
