// softmarch/reference/xpbd/xpbd.cpp — XPBD for tetrahedral soft bodies, the reference.
//
// Sources:
//   [M16] Macklin, Müller, Chentanez, "XPBD: Position-Based Simulation of Compliant Constrained
//         Dynamics", MIG 2016 — eq. (18) for Δλ, Algorithm 1 for the loop.
//   [M19] Macklin et al., "Small Steps in Physics Simulation", SCA 2019 — substeps with one
//         iteration each (λ reset per substep).
//   [M20] Müller et al., "Detailed Rigid Body Simulation with Extended Position Based Dynamics",
//         SCA 2020 — §3.5 contacts and static friction as position constraints, §3.6 dynamic
//         friction and restitution in a velocity pass, Algorithm 2.
//   [M21] Macklin & Müller, "A Constraint-based Formulation of Stable Neo-Hookean Materials",
//         MIG 2021 — §4 the hydrostatic and deviatoric constraints.
//   [S18] Smith, de Goes, Kim, "Stable Neo-Hookean Flesh Simulation", TOG 2018 — eq. 13, λ' = λ + μ.
//
// The loop, per frame of length dt, with h = dt / substeps (Algorithm 2 of [M20] without rigid
// bodies):
//   for each substep:
//     1. predict:     v += h g;  x_prev = x;  x += h v          (pinned particles, w = 0, stay;
//                     a moving pin's particles go to their path's point at the substep's end,
//                     pin_path(t + h), core/xpbd.h)
//     2. λ = 0 for every constraint                              ([M16] Alg. 1 line 5, per substep)
//     2b. inversion recovery: the edges of every tet whose volume constraint saw V ≤ 0 in the last
//        sweep before (or, for the first substep, in the initial state) are softened for this
//        substep: α̃_e += r (w_a + w_b), r = kInversionSoftening = 5, so one projection closes at
//        most 1/(1 + r) of the edge's error. Why: with rigid edges a tet's |V| is fixed by its six
//        edge lengths (the Cayley–Menger determinant), so an inverted tet whose edges are at rest
//        cannot be taken back through flat by its volume constraint, and the exact constrained motion
//        keeps the mirror as valid a state as the rest shape (a mirrored bunny with compliance 0 kept
//        612 of 1348 tets inverted; a frame 10x too long from 1–3 m let half the body pass through
//        the other half, 611–633 inverted, and never recovered). An inverted tet is a failure of the
//        discretization, not a state of the material, so its edges yield to its volume constraint
//        until it is the right way out; then they are rigid again. r was measured, not derived
//        (docs/xpbd.md, inversion recovery): 1–30 all recover; 100 (edges nearly gone, the volume
//        constraint alone on near-flat tets) blows up. A tet that never inverts is not affected.
//     3. for each of `iterations` Gauss–Seidel sweeps, in this fixed order:
//          distance constraints in edge order, then per tet in tet order either its volume
//          constraint or its Neo-Hookean pair (deviatoric, then hydrostatic), then the collisions
//          of each particle in particle order (ground, then SDF world), with static friction.
//        Collisions come last so that no particle ends a substep inside the ground: a particle
//        that starts a substep inside would be pushed out with the velocity depth/h, and that
//        feeds energy in. Tried and rejected: collisions first keeps a falling bunny's volume 7x
//        better, but a bunny resting on the ground then never comes to rest (a limit cycle of
//        4e-4 J against damping 5/s; test BodyRestingOnTheGroundComesToRest).
//        3a. after the last sweep, kinetic friction for the particles in contact with the ground or
//        the SDF world whose static friction did not hold (below)
//        3b. after each sweep (and 3a), body against body (physics.body_contacts;
//        body_contact.cpp): boundary vertices that entered another body are pushed out through its
//        nearest boundary triangle, with static friction at the position level, over the ordered
//        pairs of bodies whose boxes overlap, then (physics.edge_contacts) the boundary edges that
//        pass through another body with neither end inside, at the middle of their crossing, over
//        the pairs again; after the last sweep their kinetic friction (under physics.solver direct
//        the vertex contacts are rows of its system instead, direct.cpp, and after it the edges
//        deeper than 2 |g| h² are pushed, without friction: direct_edge_pass)
//        3c. after each sweep's collisions (before 3a and 3b), the attachments between bodies
//        (the scene's "attach", core/xpbd.h Attachment) in the world's order: the vector constraint
//        C = x_p − Σ b_k x_{q_k}, its λ accumulated over the substep's sweeps (under
//        physics.solver direct, three rows of its system, direct.cpp). Two bodies tied by one
//        overlap where they are tied, so 3b leaves that pair out (BodyContacts::tied).
//     4. velocities:  v = (x − x_prev) / h
//     5. velocity pass for the particles in contact: restitution 0 (and dynamic friction under the
//        direct solve, [M20] §3.6)
//     6. damping:     v *= max(0, 1 − damping h)   (linear drag of rate `damping`, 1/s)
//
// Conventions (core/xpbd.h states them for every backend):
//   - mass lumping: density · V0 / 4 per tet corner; w = 1/m.
//   - distance: C = |x_a − x_b| − l0, ∇_a C = n = (x_a − x_b)/|x_a − x_b|, ∇_b C = −n; α in m/N.
//   - volume: C = V − V0, V = (1/6) (x1−x0)×(x2−x0)·(x3−x0); ∇_1 C = (1/6)(x2−x0)×(x3−x0),
//     ∇_2 C = (1/6)(x3−x0)×(x1−x0), ∇_3 C = (1/6)(x1−x0)×(x2−x0), ∇_0 C = −(∇_1 + ∇_2 + ∇_3);
//     α in m⁵/N (U = C²/(2α)).
//   - every constraint: α̃ = α / h², Δλ = (−C − α̃ λ) / (Σ_i w_i |∇_i C|² + α̃), λ += Δλ,
//     x_i += w_i ∇_i C Δλ ([M16] eq. 18 and 17, with the diagonal mass matrix M⁻¹ = diag(w)).
//   - Neo-Hookean [M21]: F = D_s D_m⁻¹. Deviatoric C_D = ‖F‖_F, ∂C_D/∂F = F / ‖F‖_F,
//     α_D = 1/(μ V0). Hydrostatic C_H = det F − γ, γ = 1 + μ/λ', ∂C_H/∂F = cof F =
//     [f1×f2, f2×f0, f0×f1] (columns f_k of F), α_H = 1/(λ' V0). Position gradients: the columns of
//     (∂C/∂F) D_m⁻ᵀ for x1, x2, x3, and minus their sum for x0. The pair is solved together as
//     one 2×2 system per tet, each constraint with its own λ (solve_neo_hookean says why).
//   - collisions: a particle below the ground (y < height) is moved to y = height; a particle
//     inside the SDF world (f(x) < 0) is moved by −f(x)/L along the unit gradient, L the tree's
//     Lipschitz bound (1 for exact and bound SDFs: a bound moves it at most to the surface, and
//     later sweeps and substeps finish the job). The move, of depth d, is a contact constraint
//     with compliance 0; d is this contact's (the ground's, or the SDF world's) depth accumulated
//     over the substep's sweeps so far, the normal λ of [M20] (times w), not the last push alone.
//   - static friction ([M20] eq. 26–27 for a particle against static geometry, with its tangential
//     multiplier accumulated as every XPBD multiplier is): each contact keeps F, the tangential
//     correction it has made in this substep (m). At each of its projections the correction that
//     would cancel the substep's tangential motion Δp_t = (x − x_prev)_t is added, F' = F − Δp_t,
//     and F' is kept inside the cone: F' as it is when |F'| ≤ μ_s d, else F' μ_s d / |F'|; the
//     particle moves by F' − F. A contact that pushed earlier in the substep does this also in the
//     sweeps where the particle is not inside (d stands for the substep; the SDF's with its last
//     normal). Before (the sweeps' test |Δp_t| < μ_s d on the remaining motion alone, each sweep
//     anew) the friction grew with the iterations, since each sweep's small drift passed the test
//     again: a block on an incline at tan θ 0.7 slid 0.40531 m in 0.5 s at 1 iteration and
//     0.19683 m at 16 (Coulomb: 0.40183); now 0.40327 and 0.40184 (test
//     BlockOnAnInclineFrictionDoesNotGrowWithIterations).
//   - kinetic friction (step 3a, after the sweeps): a contact that still slips over the substep by
//     s = |Δp_t| (static friction cancelled all it could) slides, and its friction is lowered from
//     |F| toward Coulomb's kinetic bound μ_d d by at most s: x −= F/|F| min(|F| − μ_d d, s), at the
//     position level, so that the velocity (step 4) carries it. A contact that does not move
//     (s = 0) keeps its static friction even on the cone's edge, which is how a body holds where
//     some of its contacts carry more than their share of the load: a cube on an incline loads its
//     downhill corners with (cos θ + sin θ)/2 of its weight and its uphill ones with
//     (cos θ − sin θ)/2, so from tan θ = μ_s/(1 + μ_s) the uphill ones are on the cone's edge and
//     the downhill ones carry the rest, up to tan θ = μ_s. Were the uphill ones to slide at μ_d,
//     it would hold only to tan θ = (μ_s + μ_d)/(2 − μ_s + μ_d) (0.444 for μ_s 0.5, μ_d 0.3; test
//     BlockOnAnInclineSticksBelowTheStaticAngle). One that slips by (μ_s − μ_d) d or more gets
//     exactly μ_d d, whose velocity change μ_d d / h is Coulomb's ([M20] eq. 30, the normal
//     impulse of depth d over the substep being m d / h). In between, friction falls from static to
//     kinetic over a slip of (μ_s − μ_d) d: a particle on an incline with tan θ > μ_s starts to
//     slide within ⌈(μ_s − μ_d) / (tan θ − μ_s)⌉ substeps (test StaticAndDynamicFrictionOnAnIncline).
//   - restitution 0 (step 5): an approaching normal velocity (v·n < 0) is removed. Under
//     physics.solver direct, which has no positional friction against the ground and the SDF
//     world but stick rows (direct.cpp), the velocity pass applies the kinetic rule instead:
//     v_t −= v_t/|v_t| · min(μ_d (d / h + max(0, −v·n)), |v_t|), the normal impulse being the
//     solve's and the restitution's.
//   - a distance constraint whose particles coincide (|x_a − x_b| ≤ 1e-12 l0) has no gradient and
//     is skipped for that sweep; a constraint whose denominator is 0 (all its particles pinned) too.
#include "reference/xpbd/xpbd.h"

#include <stdexcept>

#include "reference/sdf/sdf.h"

namespace softmarch::ref {

ReferenceSimulation::ReferenceSimulation(const SoftBodyWorld& world, XpbdOptions opts)
    : w_(world), opts_(opts), x_(world.x), x_prev_(world.x), v_(world.v) {
  lambda_edge_.assign(w_.edges.size(), 0.0);
  lambda_vol_.assign(w_.tets.size(), 0.0);
  lambda_dev_.assign(w_.tets.size(), 0.0);
  lambda_hyd_.assign(w_.tets.size(), 0.0);
  lambda_ground_.assign(x_.size(), 0.0);
  lambda_sdf_.assign(x_.size(), 0.0);
  lambda_stick_.assign(x_.size(), {0.0, 0.0, 0.0, 0.0});
  lambda_attach_.assign(w_.attachments.size(), Vec3d::Zero());
  if (opts_.pbd && w_.physics.solver == Physics::Solver::Direct)
    throw std::invalid_argument("the PBD comparison option applies to Gauss-Seidel sweeps, not to physics.solver direct");
  contact_.assign(x_.size(), Contact{});
  touched_.assign(x_.size(), 0);
  body_of_.assign(x_.size(), -1);
  for (std::size_t b = 0; b < w_.bodies.size(); ++b)
    for (int i = w_.bodies[b].vertex_begin; i < w_.bodies[b].vertex_end; ++i) body_of_[static_cast<std::size_t>(i)] = static_cast<int>(b);
  if (w_.sdf) sdf_lipschitz_ = std::max(1.0, lipschitz(*w_.sdf));
  if (w_.physics.body_contacts && w_.bodies.size() >= 2) body_contacts_.emplace(w_);
  tet_edges_ = tet_edge_indices(w_);
  tet_inverted_.assign(w_.tets.size(), 0);
  edge_softened_.assign(w_.edges.size(), 0);
  for (std::size_t t = 0; t < w_.tets.size(); ++t) {
    const auto& q = w_.tets[t];
    if (w_.nh_mu[t] > 0 || w_.volume_compliance[t] < 0) continue;
    tet_inverted_[t] = tet_shape_matrix(x_[static_cast<std::size_t>(q[0])], x_[static_cast<std::size_t>(q[1])],
                                        x_[static_cast<std::size_t>(q[2])], x_[static_cast<std::size_t>(q[3])])
                           .determinant() <= 0;
  }
}

void ReferenceSimulation::project(double C, const Vec3d* grad, const int* idx, int n, double alpha, double h,
                                  double& lambda) {
  double denom = 0;
  for (int k = 0; k < n; ++k) denom += w_.inv_mass[static_cast<std::size_t>(idx[k])] * grad[k].squaredNorm();
  double dlambda;
  if (opts_.pbd) {
    // PBD [Müller et al. 2007, eq. 9]: s = −C / Σ w |∇C|², scaled by the stiffness k.
    if (!(denom > 0)) return;
    dlambda = -opts_.pbd_stiffness * C / denom;
  } else {
    const double alpha_tilde = alpha / (h * h);  // [M16] eq. 18: α̃ = α / Δt²
    denom += alpha_tilde;
    if (!(denom > 0)) return;
    dlambda = (-C - alpha_tilde * lambda) / denom;
    lambda += dlambda;
  }
  for (int k = 0; k < n; ++k) {
    const auto i = static_cast<std::size_t>(idx[k]);
    x_[i] += w_.inv_mass[i] * dlambda * grad[k];
  }
}

void ReferenceSimulation::solve_distance(std::size_t e, double h) {
  const int a = w_.edges[e][0], b = w_.edges[e][1];
  const Vec3d d = x_[static_cast<std::size_t>(a)] - x_[static_cast<std::size_t>(b)];
  const double l = d.norm();
  if (!(l > 1e-12 * w_.edge_rest[e])) return;  // coincident particles: no direction
  const Vec3d n = d / l;
  const Vec3d grad[2] = {n, -n};
  const int idx[2] = {a, b};
  project(l - w_.edge_rest[e], grad, idx, 2, edge_compliance(e, h), h, lambda_edge_[e]);
}

double ReferenceSimulation::edge_compliance(std::size_t e, double h) const {
  double alpha = w_.edge_compliance[e];
  if (edge_softened_[e]) {
    const auto a = static_cast<std::size_t>(w_.edges[e][0]), b = static_cast<std::size_t>(w_.edges[e][1]);
    alpha += kInversionSoftening * (w_.inv_mass[a] + w_.inv_mass[b]) * h * h;
  }
  return alpha;
}

double ReferenceSimulation::volume_gradients(std::size_t t, Vec3d* grad) const {
  const auto& q = w_.tets[t];
  const Vec3d &x0 = x_[static_cast<std::size_t>(q[0])], &x1 = x_[static_cast<std::size_t>(q[1])],
              &x2 = x_[static_cast<std::size_t>(q[2])], &x3 = x_[static_cast<std::size_t>(q[3])];
  grad[1] = (x2 - x0).cross(x3 - x0) / 6.0;
  grad[2] = (x3 - x0).cross(x1 - x0) / 6.0;
  grad[3] = (x1 - x0).cross(x2 - x0) / 6.0;
  grad[0] = -(grad[1] + grad[2] + grad[3]);
  return (x1 - x0).cross(x2 - x0).dot(x3 - x0) / 6.0;
}

void ReferenceSimulation::solve_volume(std::size_t t, double h) {
  Vec3d grad[4];
  const double V = volume_gradients(t, grad);
  tet_inverted_[t] = V <= 0;
  project(V - w_.tet_rest_volume[t], grad, w_.tets[t].data(), 4, w_.volume_compliance[t], h, lambda_vol_[t]);
}

bool ReferenceSimulation::neo_hookean_gradients(std::size_t t, double& CD, double& CH, Vec3d* gD, Vec3d* gH) const {
  const auto& q = w_.tets[t];
  const Mat3d& Dm_inv = w_.tet_inv_rest[t];
  const Mat3d F = tet_shape_matrix(x_[static_cast<std::size_t>(q[0])], x_[static_cast<std::size_t>(q[1])],
                               x_[static_cast<std::size_t>(q[2])], x_[static_cast<std::size_t>(q[3])]) *
                  Dm_inv;
  // Position gradients from ∂C/∂F: the columns of (∂C/∂F) D_m⁻ᵀ for x1..x3, minus their sum for x0.
  auto positions_gradient = [&](const Mat3d& dCdF, Vec3d* grad) {
    const Mat3d G = dCdF * Dm_inv.transpose();
    grad[1] = G.col(0);
    grad[2] = G.col(1);
    grad[3] = G.col(2);
    grad[0] = -(grad[1] + grad[2] + grad[3]);
  };
  // Deviatoric C_D = ‖F‖_F, ∂C_D/∂F = F/‖F‖_F; hydrostatic C_H = det F − γ, ∂C_H/∂F = cof F.
  CD = F.norm();
  if (!(CD > 0)) return false;  // all four corners coincide: no gradient
  Mat3d cof;
  cof.col(0) = F.col(1).cross(F.col(2));
  cof.col(1) = F.col(2).cross(F.col(0));
  cof.col(2) = F.col(0).cross(F.col(1));
  CH = F.determinant() - (1 + w_.nh_mu[t] / w_.nh_lambda[t]);
  positions_gradient(F / CD, gD);
  positions_gradient(cof, gH);
  return true;
}

void ReferenceSimulation::solve_neo_hookean(std::size_t t, double h) {
  const auto& q = w_.tets[t];
  const double V0 = w_.tet_rest_volume[t], mu = w_.nh_mu[t], lam = w_.nh_lambda[t];
  double CD, CH;
  Vec3d gD[4], gH[4];
  if (!neo_hookean_gradients(t, CD, CH, gD, gH)) return;
  const double aD = 1.0 / (mu * V0 * h * h), aH = 1.0 / (lam * V0 * h * h);  // α̃ = α/h²
  if (opts_.pbd) {  // PBD has no Neo-Hookean model; the comparison test uses distance constraints
    project(CD, gD, q.data(), 4, 0.0, h, lambda_dev_[t]);
    return;
  }
  // The pair solved together ([M21] §5): the 2×2 system of the XPBD update for two constraints,
  //   [gDᵀW gD + α̃_D   gDᵀW gH      ] [ΔλD]   [−C_D − α̃_D λ_D]
  //   [gHᵀW gD         gHᵀW gH + α̃_H] [ΔλH] = [−C_H − α̃_H λ_H].
  // Solved one after the other instead, a tet at rest (F = I) is not a fixed point of one sweep:
  // the deviatoric step shrinks it, the hydrostatic step only partly undoes that, and the bar of
  // test NeoHookeanBarSagMatchesElasticity vibrates instead of settling. Together, the two
  // gradients at F = I are parallel (gH = √3 gD) and the rest state is kept exactly.
  double A = aD, B = 0, D = aH;
  for (int k = 0; k < 4; ++k) {
    const double wk = w_.inv_mass[static_cast<std::size_t>(q[static_cast<std::size_t>(k)])];
    A += wk * gD[k].squaredNorm();
    B += wk * gD[k].dot(gH[k]);
    D += wk * gH[k].squaredNorm();
  }
  const double rD = -CD - aD * lambda_dev_[t], rH = -CH - aH * lambda_hyd_[t];
  const double det = A * D - B * B;  // > 0: Gram matrix plus a positive diagonal
  if (!(det > 0)) return;
  const double dD = (D * rD - B * rH) / det, dH = (A * rH - B * rD) / det;
  lambda_dev_[t] += dD;
  lambda_hyd_[t] += dH;
  for (int k = 0; k < 4; ++k) {
    const auto i = static_cast<std::size_t>(q[static_cast<std::size_t>(k)]);
    x_[i] += w_.inv_mass[i] * (dD * gD[k] + dH * gH[k]);
  }
}

void ReferenceSimulation::solve_collisions(std::size_t i, bool friction) {
  if (w_.inv_mass[i] == 0) return;
  const int b = body_of_[i];
  const double mu_s = b >= 0 && friction ? w_.bodies[static_cast<std::size_t>(b)].static_friction : 0.0;
  const bool positional = b >= 0 && friction && (mu_s > 0 || w_.bodies[static_cast<std::size_t>(b)].dynamic_friction > 0);
  // Static friction: the correction that cancels this substep's tangential motion, added to what
  // this contact has corrected so far, and the sum kept within the cone μ_s d (the accumulated
  // multiplier of [M20] eq. 26–27; see the header).
  auto friction_of = [&](const Vec3d& n, double Contact::*own, Vec3d Contact::*own_friction) {
    Contact& c = contact_[i];
    c.friction_at_position = true;
    Vec3d& F = c.*own_friction;
    const Vec3d dp = x_[i] - x_prev_[i];
    const Vec3d wanted = F - (dp - dp.dot(n) * n);
    const double len = wanted.norm(), cone = mu_s * c.*own;
    const Vec3d next = len <= cone ? wanted : wanted * (cone / len);
    x_[i] += next - F;
    F = next;
  };
  auto contact = [&](const Vec3d& n, double depth, double Contact::*own, Vec3d Contact::*own_friction) {
    x_[i] += depth * n;
    Contact& c = contact_[i];
    c.active = true;
    c.normal = n;
    c.depth += depth;
    c.*own += depth;
    if (positional) friction_of(n, own, own_friction);
  };
  // A contact that pushed earlier in this substep keeps its friction in the sweeps where the
  // particle is not inside (the constraints lifted it): its normal impulse d over the substep
  // stands, and without this the tangential drift those sweeps add went uncancelled (the float twin
  // lost its hold on a block from 16 iterations on).
  Contact& c = contact_[i];
  if (w_.physics.ground_height) {
    if (x_[i].y() < *w_.physics.ground_height)
      contact(Vec3d::UnitY(), *w_.physics.ground_height - x_[i].y(), &Contact::ground_depth, &Contact::ground_friction);
    else if (positional && c.ground_depth > 0)
      friction_of(Vec3d::UnitY(), &Contact::ground_depth, &Contact::ground_friction);
  }
  if (w_.sdf) {
    const SdfSample s = evaluate_with_gradient(*w_.sdf, x_[i]);
    const double gn = s.gradient.norm();
    if (s.distance < 0 && gn > 0) {
      c.sdf_normal = s.gradient / gn;
      contact(c.sdf_normal, -s.distance / sdf_lipschitz_, &Contact::sdf_depth, &Contact::sdf_friction);
    } else if (positional && c.sdf_depth > 0) {
      friction_of(c.sdf_normal, &Contact::sdf_depth, &Contact::sdf_friction);
    }
  }
}

// Δλ = (−C − α̃ λ) / (w_p + Σ b_k² w_k + α̃) for the vector C = x_p − Σ b_k x_k (each coordinate
// is a constraint with the same gradient norm, so one denominator serves the three).
void ReferenceSimulation::solve_attachment(std::size_t j, double h) {
  const Attachment& a = w_.attachments[j];
  const auto p = static_cast<std::size_t>(a.particle);
  double denom = w_.inv_mass[p];
  for (std::size_t k = 0; k < 4; ++k) denom += a.weight[k] * a.weight[k] * w_.inv_mass[static_cast<std::size_t>(a.corner[k])];
  const double alpha = a.compliance / (h * h);
  if (denom + alpha <= 0) return;  // every particle pinned and α = 0: nothing can move
  Vec3d q = Vec3d::Zero();
  for (std::size_t k = 0; k < 4; ++k) q += a.weight[k] * x_[static_cast<std::size_t>(a.corner[k])];
  const Vec3d C = x_[p] - q;
  const Vec3d dl = (-C - alpha * lambda_attach_[j]) / (denom + alpha);
  lambda_attach_[j] += dl;
  x_[p] += w_.inv_mass[p] * dl;
  for (std::size_t k = 0; k < 4; ++k) {
    const auto c = static_cast<std::size_t>(a.corner[k]);
    x_[c] -= a.weight[k] * w_.inv_mass[c] * dl;
  }
}

void ReferenceSimulation::solve_kinetic_friction(std::size_t i) {
  const Contact& c = contact_[i];
  if (!c.active || !c.friction_at_position) return;
  const double mu_d = w_.bodies[static_cast<std::size_t>(body_of_[i])].dynamic_friction;
  const Vec3d dp = x_[i] - x_prev_[i];
  const Vec3d slip = dp - dp.dot(c.normal) * c.normal;
  const double slip_len = slip.norm(), kinetic = mu_d * c.depth;  // m: Coulomb's bound times h² / m
  const Vec3d F = c.ground_friction + c.sdf_friction;
  const double f = F.norm();
  if (f > kinetic) x_[i] -= F / f * std::min(f - kinetic, slip_len);
  else if (slip_len > 0) x_[i] -= slip / slip_len * std::min(kinetic - f, slip_len);
}

void ReferenceSimulation::solve_velocities(double h) {
  for (std::size_t i = 0; i < x_.size(); ++i) {
    const Contact& c = contact_[i];
    if (!c.active) continue;
    const int b = body_of_[i];
    const double vn = v_[i].dot(c.normal);
    Vec3d vt = v_[i] - vn * c.normal;
    if (!c.friction_at_position) {
      // The direct solve (direct.cpp): dynamic friction here; a contact its stick rows held has
      // v_t ≈ 0. Coulomb's bound is on the whole normal impulse of the substep, the solve's (m d / h)
      // and this pass's restitution (m |v_n| when approaching): with the solve's alone a sliding
      // block's contacts carried 0.31% less than its weight and it slid 0.48% past the bracket
      // (0.40711 m against 0.40518); with both, 1.00018 of its weight and 0.23% past (0.40612 m).
      const double mu_d = b >= 0 ? w_.bodies[static_cast<std::size_t>(b)].dynamic_friction : 0.0;
      const double vt_len = vt.norm();
      if (vt_len > 0) vt -= vt / vt_len * std::min(mu_d * (c.depth / h + std::max(0.0, -vn)), vt_len);
    }
    v_[i] = vt + std::max(vn, 0.0) * c.normal;  // restitution 0
  }
}

void ReferenceSimulation::substep(double h) {
  const Physics& ph = w_.physics;
  const std::size_t n = x_.size();
  // 1. predict
  for (std::size_t i = 0; i < n; ++i) {
    x_prev_[i] = x_[i];
    if (w_.inv_mass[i] == 0) continue;
    v_[i] += h * ph.gravity;
    x_[i] += h * v_[i];
  }
  ++substeps_done_;
  const double t_end = static_cast<double>(substeps_done_) * h;
  for (const PinMotion& m : w_.pin_motions)
    for (int i : m.particles) x_[static_cast<std::size_t>(i)] = pin_path(m, w_.x[static_cast<std::size_t>(i)], t_end);
  // 2. λ = 0, contacts cleared (the direct solve keeps the Neo-Hookean pair's last ones, direct.cpp)
  if (ph.solver == Physics::Solver::Direct) {
    lambda_dev_prev_ = lambda_dev_;
    lambda_hyd_prev_ = lambda_hyd_;
  }
  clear_multipliers_and_contacts();
  // 2b. inversion recovery: soften the edges of the tets that were inverted
  std::fill(edge_softened_.begin(), edge_softened_.end(), 0);
  for (std::size_t t = 0; t < w_.tets.size(); ++t)
    if (tet_inverted_[t])
      for (int e : tet_edges_[t])
        if (e >= 0) edge_softened_[static_cast<std::size_t>(e)] = 1;
  // 3. Gauss–Seidel sweeps, or (physics.solver direct, direct.cpp) every constraint and contact
  // solved together per iteration, then one collision projection per particle. A substep in which
  // the direct solve reported trouble (a Gauss–Newton step that raised its rows' residual: the
  // linearization out of its range; a failed factorization; the active set at its cap) is solved
  // again from its prediction by the sweeps, which stay finite where its rows cannot all hold
  // (test XpbdDirect.PinnedBlockStartedInTheGroundFallsBackToTheSweeps); trouble() says so.
  if (ph.solver == Physics::Solver::Direct) {
    const std::vector<Vec3d> predicted = x_;
    const std::vector<char> inverted = tet_inverted_, touched = touched_;
    const int troubles = direct_rising_ + direct_failed_ + direct_capped_;
    for (int it = 0; it < ph.iterations; ++it) solve_direct(h, it == 0, it + 1 == ph.iterations);
    if (direct_rising_ + direct_failed_ + direct_capped_ == troubles) {
      for (std::size_t i = 0; i < n; ++i) solve_collisions(i, false);
      if (body_contacts_ && ph.edge_contacts) direct_edge_pass();
    } else {
      x_ = predicted;
      tet_inverted_ = inverted;
      touched_ = touched;
      clear_multipliers_and_contacts();
      ++direct_fallbacks_;
      sweeps(h);
    }
  } else {
    sweeps(h);
  }
  // 4. velocities from positions
  for (std::size_t i = 0; i < n; ++i) v_[i] = (x_[i] - x_prev_[i]) / h;
  // 5. restitution and dynamic friction
  solve_velocities(h);
  // 6. damping
  if (ph.damping > 0) {
    const double s = std::max(0.0, 1.0 - ph.damping * h);
    for (auto& vi : v_) vi *= s;
  }
  for (std::size_t i = 0; i < n; ++i)
    if (contact_[i].active) touched_[i] = 1;
}

void ReferenceSimulation::clear_multipliers_and_contacts() {
  std::fill(lambda_edge_.begin(), lambda_edge_.end(), 0.0);
  std::fill(lambda_vol_.begin(), lambda_vol_.end(), 0.0);
  std::fill(lambda_dev_.begin(), lambda_dev_.end(), 0.0);
  std::fill(lambda_hyd_.begin(), lambda_hyd_.end(), 0.0);
  std::fill(lambda_ground_.begin(), lambda_ground_.end(), 0.0);
  std::fill(lambda_sdf_.begin(), lambda_sdf_.end(), 0.0);
  std::fill(lambda_stick_.begin(), lambda_stick_.end(), std::array<double, 4>{0.0, 0.0, 0.0, 0.0});
  std::fill(lambda_attach_.begin(), lambda_attach_.end(), Vec3d::Zero());
  lambda_body_.clear();
  lambda_body_stick_.clear();
  body_held_.clear();
  std::fill(contact_.begin(), contact_.end(), Contact{});
}

// 3. The Gauss–Seidel sweeps: each iteration every constraint in order, then the collisions.
void ReferenceSimulation::sweeps(double h) {
  const std::size_t n = x_.size();
  for (int it = 0; it < w_.physics.iterations; ++it) {
    for (std::size_t e = 0; e < w_.edges.size(); ++e)
      if (w_.edge_compliance[e] >= 0) solve_distance(e, h);
    for (std::size_t t = 0; t < w_.tets.size(); ++t) {
      if (w_.nh_mu[t] > 0) solve_neo_hookean(t, h);
      else if (w_.volume_compliance[t] >= 0) solve_volume(t, h);
    }
    for (std::size_t i = 0; i < n; ++i) solve_collisions(i);
    // 3c. attachments between bodies, in the world's order (after the collisions, as the body
    // pass: they tie one body to another, as the pass keeps one out of another)
    for (std::size_t j = 0; j < w_.attachments.size(); ++j) solve_attachment(j, h);
    const bool last = it + 1 == w_.physics.iterations;
    // 3a. after the last sweep, kinetic friction against the ground and the SDF world
    if (last)
      for (std::size_t i = 0; i < n; ++i) solve_kinetic_friction(i);
    // 3b. body against body, after each sweep (the direct solve has them as rows of its system),
    // after 3a: its pushes are the last moves before the velocities, so that no later move can
    // leave a vertex inside another body (the benchmark's 100 bunnies gave the same bits either
    // way: there 3a and the pass moved different particles)
    if (body_contacts_) body_pass(last);
  }
}

// Edge contacts under the direct solve (physics.edge_contacts), whose system has rows for the
// vertex contacts only: after its collision projection, one pass of body_contact.cpp's edge
// contacts over the ordered pairs whose boxes overlap, in body order, without friction (x_prev not
// given), for edges deeper than BodyContacts::deep_edge only: every vertex of the pair's first
// body is given as held, so that the edge rule leaves every edge less deep to the rows, which carry
// the resting load and its friction. With every edge pushed, the frictionless pushes of the slab's
// top edges under a resting block took the load from its rows' friction cones and the block slid
// at tan θ 0.4 below μ_s 0.5 (0.112 m in 0.5 s; the rows alone hold it: BlockSlidingOnASlab-
// FollowsCoulomb).
void ReferenceSimulation::direct_edge_pass() {
  const int nb = body_contacts_->bodies();
  std::vector<Aabb> boxes;
  for (int b = 0; b < nb; ++b) boxes.push_back(body_contacts_->box(b, x_.data()));
  for (int a = 0; a < nb; ++a) {
    BodyContacts::HeldList held;  // sorted by vertex
    for (int i = body_contacts_->vertex_begin(a); i < body_contacts_->vertex_end(a); ++i) {
      BodyContacts::Held h;
      h.p = i;
      held.push_back(h);
    }
    for (int b = 0; b < nb; ++b) {
      const Aabb &ba = boxes[static_cast<std::size_t>(a)], &bb = boxes[static_cast<std::size_t>(b)];
      if (a == b || body_contacts_->tied(a, b) || Aabb::intersect(ba, bb).empty()) continue;  // tied: no contacts
      BodyContacts::HeldList list = held;  // the pass adds its edge contacts to it
      body_contacts_->resolve(a, b, ba, bb, x_.data(), w_.inv_mass.data(), touched_.data(), nullptr, &list, true,
                              BodyContacts::Part::Edges);
    }
  }
}

// One pass of body against body: the ordered pairs whose boxes overlap, or that hold contacts from
// an earlier pass of this substep (their friction goes on), in body order.
void ReferenceSimulation::body_pass(bool last) {
  const int nb = body_contacts_->bodies();
  for (const auto part : {BodyContacts::Part::Vertices, BodyContacts::Part::Edges}) {
    if (part == BodyContacts::Part::Edges && !w_.physics.edge_contacts) break;
    std::vector<Aabb> boxes;  // taken again for the edges: the vertex contacts moved the bodies
    for (int b = 0; b < nb; ++b) boxes.push_back(body_contacts_->box(b, x_.data()));
    for (int a = 0; a < nb; ++a)
      for (int b = 0; b < nb; ++b) {
        if (a == b || body_contacts_->tied(a, b)) continue;  // tied by an attachment: no contacts
        const Aabb &ba = boxes[static_cast<std::size_t>(a)], &bb = boxes[static_cast<std::size_t>(b)];
        const auto held = body_held_.find({a, b});
        if (Aabb::intersect(ba, bb).empty() && held == body_held_.end()) continue;
        BodyContacts::HeldList& list = held != body_held_.end() ? held->second : body_held_[{a, b}];
        body_contacts_->resolve(a, b, ba, bb, x_.data(), w_.inv_mass.data(), touched_.data(), x_prev_.data(), &list, last,
                                part);
      }
  }
}

void ReferenceSimulation::step_frame() {
  const double h = w_.physics.dt / w_.physics.substeps;
  direct_solves_ = direct_capped_ = direct_rising_ = direct_failed_ = direct_fallbacks_ = 0;
  direct_worst_rise_ = 0;
  std::fill(touched_.begin(), touched_.end(), 0);
  for (int s = 0; s < w_.physics.substeps; ++s) substep(h);
  contacts_ = 0;
  for (char t : touched_) contacts_ += t;
}

SimState ReferenceSimulation::state() const { return SimState{x_, v_, contacts_}; }

namespace {
class ReferenceBackend final : public SimulateBackend {
 public:
  std::string name() const override { return "reference"; }
  BackendRole role() const override { return BackendRole::Reference; }
  std::string description() const override {
    return "XPBD, double, Gauss-Seidel in a fixed order (reference/xpbd)";
  }
  std::unique_ptr<Simulation> create(const SoftBodyWorld& world, std::string* why) const override {
    try {
      return std::make_unique<ReferenceSimulation>(world);
    } catch (const std::invalid_argument& e) {
      if (why) *why = e.what();
      return nullptr;
    }
  }
};
}  // namespace

void register_simulate_backend(Registry& r) { r.add(std::make_unique<ReferenceBackend>()); }

}  // namespace softmarch::ref
