// softmarch/reference/sdf/primitives.h — the SDF primitives, double precision, in local
// coordinates. Formulas after Inigo Quilez, "distance functions"
// (https://iquilezles.org/articles/distfunctions/); each function names its original.
#pragma once

#include "core/math.h"
#include "core/sdf_node.h"

namespace softmarch::ref {

double sd_sphere(const Vec3d& p, double r);                        // sdSphere
double sd_box(const Vec3d& p, const Vec3d& b);                     // sdBox
double sd_round_box(const Vec3d& p, const Vec3d& b, double r);     // sdRoundBox (b outer)
double sd_plane(const Vec3d& p, const Vec3d& n, double offset);    // sdPlane, as n·p − offset
double sd_torus(const Vec3d& p, double R, double r);               // sdTorus
double sd_capsule(const Vec3d& p, const Vec3d& a, const Vec3d& b, double r);  // sdCapsule
double sd_capped_cylinder(const Vec3d& p, double r, double h);     // sdCappedCylinder
double sd_capped_cone(const Vec3d& p, double h, double r1, double r2);  // sdCappedCone
double sd_ellipsoid(const Vec3d& p, const Vec3d& radii);           // scaled sphere, a 1-Lipschitz bound
double sd_ellipsoid_quilez(const Vec3d& p, const Vec3d& radii);    // sdEllipsoid (improved): not used, see .cpp
double sd_octahedron(const Vec3d& p, double s);                    // sdOctahedron (exact)

// The primitive of node n at local point p (no transform applied).
double primitive_distance(const SdfNode& n, const Vec3d& p);

// Quadratic smooth minimum (Quilez, "smooth minimum", polynomial version):
//   h = clamp(1/2 + (b − a)/(2k), 0, 1),  smin = mix(b, a, h) − k h (1 − h).
// It satisfies min(a, b) − k/4 ≤ smin ≤ min(a, b) and ∂smin/∂a = h, ∂smin/∂b = 1 − h, so it is
// 1-Lipschitz in (a, b) under the max norm. *h_out receives h.
double smin(double a, double b, double k, double* h_out = nullptr);

}  // namespace softmarch::ref
