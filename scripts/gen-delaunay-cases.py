#!/usr/bin/env python3
"""Writes fixtures/conformance/delaunay/cases.json: every point set of conformance/point_sets.h
through every delaunay backend — validity, agreement with the reference (and with CGAL in general
position), and invariance under shuffling (general position). Run from the repository root."""
import json
import os

# kind: (n quick, n full, general position?)
KINDS = {
    "uniform": (2000, 100000, True),
    "clustered": (2000, 50000, True),
    "sphere": (1000, 20000, True),
    "sphere_center": (1000, 20000, True),
    "grid": (8, 20, False),
    "grid_scaled": (8, 20, False),
    "grid_duplicates": (8, 16, False),
    "grid_ulps": (8, 16, False),
    "collinear_prefix": (1000, 10000, False),
    "coplanar_prefix": (1000, 10000, False),
    "slab": (1000, 10000, True),
    "shells": (1500, 15000, True),
    "integer_box": (300, 3000, False),
    "coplanar": (10, 30, False),
}
BACKENDS = ["reference", "optimized", "cgal", "cgal-parallel"]
VALID = "exact predicates throughout: a valid Delaunay tetrahedralization fails none of check_delaunay's checks"
UNIQUE_SOS = ("same exact predicates and the same symbolic perturbation by input index as the reference: "
              "the perturbed Delaunay tetrahedralization is unique, so the tet sets are equal")
UNIQUE_GP = ("in general position the Delaunay tetrahedralization is unique (no 5 points cospherical, no 4 "
             "coplanar on the hull), so every exact backend returns the same tet set")


def case(kind, metric, against, tol, desc):
    nq, nf, _ = KINDS[kind]
    c = {"id": f"delaunay.{kind}.{metric.replace('_difference', '').replace('delaunay_', '')}"
               + (f"_{against}" if metric == "tet_set_difference" else ""),
         "capability": "delaunay", "description": desc, "metric": metric,
         "inputs": {"points": kind, "n": {"quick": nq, "full": nf}, "seed": 1}, "tolerance": tol}
    if metric == "tet_set_difference":
        c["against"] = against
    return c


cases = []
for kind, (nq, nf, gp) in KINDS.items():
    cases.append(case(kind, "delaunay_invalid", None, {"default": {"value": 0, "derivation": VALID}},
                      f"{kind}: orientation, empty spheres, hull volume, Euler characteristic, every point used"))
    tol = {"optimized": {"value": 0, "derivation": UNIQUE_SOS}}
    if gp:
        for b in ("cgal", "cgal-parallel"):
            tol[b] = {"value": 0, "derivation": UNIQUE_GP}
    cases.append(case(kind, "tet_set_difference", "reference", tol,
                      f"{kind}: the same tet set as the reference" +
                      ("" if gp else " (CGAL perturbs ties differently: compared in general position only)")))
    if gp:
        cases.append(case(kind, "shuffle_difference", None,
                          {"default": {"value": 0, "derivation": UNIQUE_GP}},
                          f"{kind}: the tet set does not depend on the input order"))

root = os.path.join("fixtures", "conformance", "delaunay")
os.makedirs(root, exist_ok=True)
with open(os.path.join(root, "cases.json"), "w") as f:
    json.dump({"cases": cases}, f, indent=2)
    f.write("\n")
print(f"wrote {len(cases)} cases")
