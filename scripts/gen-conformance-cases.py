#!/usr/bin/env python3
"""Writes the built-in SDF conformance cases to fixtures/conformance/sdf/*.json.

The case files are committed; this script is how they were made, so a change to a tolerance or a
shape is one edit here and one run. Every tolerance carries its one-line derivation.
"""
import json
import os

OUT = os.path.join(os.path.dirname(__file__), "..", "fixtures", "conformance", "sdf")

# --- tolerances, with their derivations -----------------------------------------------------------
EPS_D = "double: ~20 operations on coordinates |p| <= 4 give <= 20 * 2^-52 * 4 = 1.8e-14; 1e-12 leaves 50x margin"
EPS_F = ("float: the query rounded to float moves it by <= 2^-24 |p| = 2.4e-7 (f is 1-Lipschitz), ~20 float "
         "operations add <= 20 * 2^-24 * 4 = 4.8e-6; 3e-5 leaves 5x margin")
REF_ABS = {"value": 1e-12, "derivation": EPS_D}
OPT_ABS = {"value": 3e-5, "derivation": EPS_F}
CGAL_ABS = {"value": 1e-9, "plus_surface_error": True, "surface_error_factor": 2,
            "derivation": "signed distance to a mesh within Hausdorff h of the surface: off the band between "
                          "the surfaces the error is <= h, inside it <= 2h (both |f| <= h); 1e-9 for Epick rounding"}
TOL = {
    "max_abs_error": {"reference": REF_ABS, "optimized": OPT_ABS, "cuda": OPT_ABS, "cgal": CGAL_ABS},
    "max_abs_error_vs_cgal": {
        "reference": {"value": 1e-9, "derivation": "the runner adds 2h of the truth mesh (see cgal tolerance); "
                                                   "1e-9 for Epick rounding"},
        "optimized": {"value": 3e-5, "derivation": "the runner adds 2h of the truth mesh; " + EPS_F},
        "cuda": {"value": 3e-5, "derivation": "the runner adds 2h of the truth mesh; " + EPS_F}},
    "sign_disagreements": {
        "reference": {"value": 0, "band": 1e-12, "derivation": "off the band |f| <= h (+ the backend's error) both "
                                                              "surfaces put a point on the same side: 0 allowed"},
        "optimized": {"value": 0, "band": 3e-5, "derivation": "as reference, band widened by the float error 3e-5"},
        "cuda": {"value": 0, "band": 3e-5, "derivation": "as reference, band widened by the float error 3e-5"}},
    "lipschitz_ratio": {
        "reference": {"value": 1e-9, "derivation": "|f(a)-f(b)| has error <= 2e-15 and |a-b| >= 1e-3: ratio "
                                                   "error <= 2e-12; 1e-9 margin"},
        "optimized": {"value": 0.06, "derivation": "float: 2 * 3e-5 absolute error over |a-b| >= 1e-3 (scale >= 1)"},
        "cuda": {"value": 0.06, "derivation": "float: 2 * 3e-5 absolute error over |a-b| >= 1e-3 (scale >= 1)"},
        "cgal": {"value": 1e-6, "derivation": "distance to a mesh is 1-Lipschitz; 1e-9 rounding over |a-b| >= 1e-3"}},
    "bound_excess": {
        "reference": {"value": 1e-12, "derivation": "zero-set samples bisected to 1e-13 scale; " + EPS_D},
        "optimized": {"value": 3e-5, "derivation": EPS_F},
        "cuda": {"value": 3e-5, "derivation": EPS_F},
        "cgal": {"value": 1e-9, "plus_surface_error": True, "derivation": "|d_mesh| <= dist + h (Hausdorff bound h)"}},
    "bounds_escapes": {
        "reference": {"value": 0, "derivation": "the box must contain the solid exactly: no slack beyond 1e-9 scale"},
        "optimized": {"value": 3e-5, "derivation": "points within the float error 3e-5 of the box may read f <= 0"},
        "cuda": {"value": 3e-5, "derivation": "points within the float error 3e-5 of the box may read f <= 0"},
        "cgal": {"value": 0, "derivation": "zero-set samples may lie h outside the mesh box (the runner adds h)"}},
}

SHAPES = {
    "sphere": {"shape": "sphere", "radius": 0.7},
    "box": {"shape": "box", "half_extents": [0.5, 0.3, 0.4], "rotate_deg": [20, 30, 40]},
    "round_box": {"shape": "round_box", "half_extents": [0.5, 0.4, 0.3], "radius": 0.1, "translate": [0.1, -0.2, 0.3]},
    "torus": {"shape": "torus", "major_radius": 0.6, "minor_radius": 0.2, "rotate_deg": [90, 0, 0]},
    "capsule": {"shape": "capsule", "a": [-0.3, -0.2, 0.1], "b": [0.4, 0.3, -0.2], "radius": 0.25},
    "capped_cylinder": {"shape": "capped_cylinder", "radius": 0.4, "half_height": 0.6, "translate": [0.2, 0, 0],
                        "scale": 1.5},
    "capped_cone": {"shape": "capped_cone", "half_height": 0.5, "radius_bottom": 0.5, "radius_top": 0.2},
    "ellipsoid": {"shape": "ellipsoid", "radii": [0.6, 0.3, 0.4], "rotate_deg": [0, 0, 25]},
    "octahedron": {"shape": "octahedron", "size": 0.6, "rotate_deg": [0, 45, 0]},
}
PLANE = {"shape": "plane", "normal": [0.3, 1, 0.2], "offset": 0.1}
REGION = {"min": [-2, -2, -2], "max": [2, 2, 2]}

SPHERE = {"shape": "sphere", "radius": 0.5, "translate": [0.3, 0, 0]}
BOX = {"shape": "box", "half_extents": [0.4, 0.4, 0.4], "translate": [-0.2, 0, 0], "rotate_deg": [0, 0, 30]}
OPERATORS = {
    "union": {"op": "union", "children": [SPHERE, BOX]},
    "subtraction": {"op": "subtraction", "children": [BOX, SPHERE]},
    "intersection": {"op": "intersection", "children": [SPHERE, BOX]},
    "smooth_union": {"op": "smooth_union", "k": 0.2, "children": [SPHERE, BOX]},
    "smooth_subtraction": {"op": "smooth_subtraction", "k": 0.2, "children": [BOX, SPHERE]},
    "smooth_intersection": {"op": "smooth_intersection", "k": 0.2, "children": [SPHERE, BOX]},
    "mask": {"op": "mask", "children": [{"shape": "torus", "major_radius": 0.6, "minor_radius": 0.2},
                                        {"shape": "box", "half_extents": [0.5, 0.5, 0.5], "translate": [0.4, 0, 0]}]},
    "clip": {"op": "clip", "normal": [0, 1, 0.3], "offset": 0.2, "children": [{"shape": "sphere", "radius": 0.6}]},
    "displace": {"op": "displace", "amplitude": 0.05, "frequency": 12, "children": [{"shape": "sphere", "radius": 0.6}]},
    "nested": {"op": "smooth_union", "k": 0.15, "translate": [0, 0.2, 0], "scale": 0.8, "children": [
        {"op": "subtraction", "children": [{"shape": "round_box", "half_extents": [0.5, 0.3, 0.5], "radius": 0.05},
                                           {"shape": "capped_cylinder", "radius": 0.2, "half_height": 0.5}]},
        {"op": "onion", "thickness": 0.03, "children": [{"shape": "sphere", "radius": 0.35, "translate": [0, 0.4, 0]}]}]},
    "issue_example": {"op": "union", "children": [
        {"shape": "plane", "normal": [0, 1, 0], "offset": 0},
        {"shape": "sphere", "radius": 0.5, "translate": [0, 0.5, 0], "material": {"color": [0.9, 0.3, 0.2]}},
        {"op": "smooth_union", "k": 0.2, "children": [
            {"shape": "box", "half_extents": [0.4, 0.4, 0.4], "translate": [1, 0.4, 0]},
            {"shape": "torus", "major_radius": 0.5, "minor_radius": 0.15, "translate": [1, 0.8, 0],
             "rotate_deg": [90, 0, 0]}]}]},
}
EXACT_OPS = {
    "round_of_box": {"op": "round", "radius": 0.1, "children": [{"shape": "box", "half_extents": [0.4, 0.3, 0.2]}]},
    "onion_of_sphere": {"op": "onion", "thickness": 0.05, "children": [{"shape": "sphere", "radius": 0.5}]},
}


def tol(metric, only=None):
    t = TOL[metric]
    return {k: v for k, v in t.items() if only is None or k in only}


def case(cid, metric, sdf, desc, samples=(20000, 200000), tol_key=None, only=None, against=None, region=None):
    c = {"id": cid, "capability": "sdf", "description": desc,
         "metric": "max_abs_error" if metric == "max_abs_error_vs_cgal" else metric,
         "inputs": {"sdf": sdf, "samples": {"quick": samples[0], "full": samples[1]}, "seed": 1},
         "tolerance": tol(tol_key or metric, only)}
    if against:
        c["against"] = against
    if region:
        c["inputs"]["region"] = region
    return c


def main():
    os.makedirs(OUT, exist_ok=True)
    for f in os.listdir(OUT):
        if f.endswith(".json"):
            os.remove(os.path.join(OUT, f))
    files = {}
    for name, sdf in SHAPES.items():
        cs = []
        exact = name != "ellipsoid"
        if exact:
            cs.append(case(f"sdf.{name}.distance", "max_abs_error", sdf,
                           "distance against the independent closed form (truth.cpp)"))
            cs.append(case(f"sdf.{name}.distance_vs_cgal", "max_abs_error_vs_cgal", sdf,
                           "distance against the signed distance to CGAL's tessellation", against="cgal"))
        else:
            cs.append(case(f"sdf.{name}.mesh_distance", "max_abs_error", sdf,
                           "the cgal tessellation against Eberly's exact ellipsoid distance "
                           "(the reference's Quilez formula is not exact: see bound_excess)", only=["cgal"]))
        cs.append(case(f"sdf.{name}.sign", "sign_disagreements", sdf,
                       "sign against CGAL Side_of_triangle_mesh at 1e5 points", samples=(100000, 1000000)))
        cs.append(case(f"sdf.{name}.lipschitz", "lipschitz_ratio", sdf, "declared Lipschitz bound on random pairs"))
        cs.append(case(f"sdf.{name}.bound", "bound_excess", sdf,
                       "|f|/L never exceeds the exact distance", samples=(20000, 200000)))
        cs.append(case(f"sdf.{name}.bounds", "bounds_escapes", sdf, "the bounding box contains the solid"))
        files[name] = cs
    files["plane"] = [
        case("sdf.plane.distance", "max_abs_error", PLANE, "distance against n.p - offset", region=REGION),
        case("sdf.plane.lipschitz", "lipschitz_ratio", PLANE, "Lipschitz bound", region=REGION),
        case("sdf.plane.bounds", "bounds_escapes", PLANE, "half-space bounds (unbounded for a slanted normal)",
             region=REGION),
    ]
    for name, sdf in EXACT_OPS.items():
        files[name] = [
            case(f"sdf.{name}.distance", "max_abs_error", sdf, "exact operator over an exact primitive: closed form"),
            case(f"sdf.{name}.lipschitz", "lipschitz_ratio", sdf, "Lipschitz bound"),
            case(f"sdf.{name}.bounds", "bounds_escapes", sdf, "bounding box"),
        ]
    for name, sdf in OPERATORS.items():
        region = REGION if name == "issue_example" else None
        files["op_" + name] = [
            case(f"sdf.op.{name}.lipschitz", "lipschitz_ratio", sdf, "Lipschitz bound of the operator", region=region),
            case(f"sdf.op.{name}.bound", "bound_excess", sdf,
                 "|f|/L never exceeds the distance to the zero set (nearest of 20000 bisected zero samples)",
                 samples=(4000, 40000), region=region),
            case(f"sdf.op.{name}.bounds", "bounds_escapes", sdf, "the bounding box contains the solid", region=region),
        ]
    for name, cs in files.items():
        with open(os.path.join(OUT, name + ".json"), "w") as f:
            json.dump({"cases": cs}, f, indent=2)
            f.write("\n")
    print(f"wrote {sum(len(c) for c in files.values())} cases in {len(files)} files to {os.path.normpath(OUT)}")


if __name__ == "__main__":
    main()
