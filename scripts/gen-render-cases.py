#!/usr/bin/env python3
"""Writes fixtures/conformance/render/cases.json: the render conformance cases.

Each scene is compared by several metrics (conformance/render_runner.cpp); every tolerance carries
its derivation. Run from the repository root: python3 scripts/gen-render-cases.py
"""
import json, math, os

EPS = 1e-4          # the scenes' hit epsilon (metres), the scene format's default
H_N = 1e-3          # the normal offset h
FLOAT_T = 2e-5      # float t error at t <= 20 m: 20 m x 8 ulp(1) = 20 x 9.5e-7

def light(kind="directional", **kw):
    l = {"type": kind}
    if kind == "directional":
        l["direction"] = kw.pop("direction", [-0.5, -1, 0.4])
    else:
        l["position"] = kw.pop("position", [2, 3, -2])
    l.update(kw)
    return l

LIGHTS = [light(intensity=0.85), light("point", position=[2.5, 3, -2.5], intensity=0.3, color=[1, 0.9, 0.8])]

def scene(sdf, eye=(0.9, 1.1, -3.0), target=(0, 0, 0), size=(128, 72), lights=None, render=None, fov=40):
    s = {"camera": {"eye": list(eye), "target": list(target), "fov_y_deg": fov, "width": size[0], "height": size[1]},
         "lights": lights if lights is not None else LIGHTS, "sdf": sdf}
    if render:
        s["render"] = render
    return s

def col(c):
    return {"material": {"color": c}}

PRIMS = {
    "sphere": {"shape": "sphere", "radius": 0.7},
    "box": {"shape": "box", "half_extents": [0.6, 0.4, 0.5], "rotate_deg": [10, 30, 0]},
    "round_box": {"shape": "round_box", "half_extents": [0.6, 0.4, 0.5], "radius": 0.12, "rotate_deg": [0, 25, 0]},
    "torus": {"shape": "torus", "major_radius": 0.6, "minor_radius": 0.2, "rotate_deg": [60, 0, 0]},
    "capsule": {"shape": "capsule", "a": [-0.5, -0.3, 0], "b": [0.5, 0.4, 0.1], "radius": 0.25},
    "capped_cylinder": {"shape": "capped_cylinder", "radius": 0.45, "half_height": 0.6, "rotate_deg": [20, 0, 10]},
    "capped_cone": {"shape": "capped_cone", "half_height": 0.6, "radius_bottom": 0.6, "radius_top": 0.2},
    "ellipsoid": {"shape": "ellipsoid", "radii": [0.8, 0.45, 0.55], "rotate_deg": [0, 30, 0]},
    "octahedron": {"shape": "octahedron", "size": 0.8, "rotate_deg": [0, 20, 0]},
}

def u(*children):
    return {"op": "union", "children": list(children)}

GROUND = {"shape": "plane", "normal": [0, 1, 0], "offset": -0.8, **col([0.6, 0.6, 0.55])}

CSG = {
    "csg_subtraction": {"op": "subtraction", "children": [{"shape": "box", "half_extents": [0.6, 0.6, 0.6]},
                                                          {"shape": "sphere", "radius": 0.75}], **col([0.8, 0.4, 0.2])},
    "csg_intersection": {"op": "intersection", "children": [{"shape": "sphere", "radius": 0.8},
                                                            {"shape": "box", "half_extents": [0.6, 0.6, 0.6], "rotate_deg": [0, 45, 0]}]},
    "csg_smooth": u({"op": "smooth_union", "k": 0.3, "translate": [-0.7, 0, 0], "children": [
                        {"shape": "sphere", "radius": 0.4, **col([0.9, 0.2, 0.2])},
                        {"shape": "box", "half_extents": [0.3, 0.3, 0.3], "translate": [0, 0.45, 0], **col([0.2, 0.3, 0.9])}]},
                    {"op": "smooth_subtraction", "k": 0.15, "translate": [0.2, 0, 0], "children": [
                        {"shape": "box", "half_extents": [0.35, 0.35, 0.35]}, {"shape": "sphere", "radius": 0.4, "translate": [0, 0.3, -0.2]}]},
                    {"op": "smooth_intersection", "k": 0.2, "translate": [1.0, 0, 0], "children": [
                        {"shape": "sphere", "radius": 0.45}, {"shape": "box", "half_extents": [0.3, 0.6, 0.3]}]}),
    "csg_offsets": u({"op": "round", "radius": 0.1, "translate": [-0.7, 0, 0], "children": [{"shape": "box", "half_extents": [0.3, 0.3, 0.3]}]},
                     {"op": "clip", "normal": [0, 0, -1], "offset": 0.0, "translate": [0.5, 0, 0], "children": [
                         {"op": "onion", "thickness": 0.05, "children": [{"shape": "sphere", "radius": 0.5}]}]}),
    "displaced_sphere": {"op": "displace", "amplitude": 0.06, "frequency": 14, "children": [{"shape": "sphere", "radius": 0.7}],
                         **col([0.5, 0.7, 0.9])},
    "csg_mask": {"op": "mask", "children": [{"shape": "torus", "major_radius": 0.6, "minor_radius": 0.25, "rotate_deg": [70, 0, 0], **col([0.3, 0.8, 0.4])},
                                            {"shape": "box", "half_extents": [0.5, 2, 2]}]},
}

cases = []

def tol(value, derivation, pixel):
    return {"value": value, "pixel": pixel, "derivation": derivation}

OPT_COLOR = tol(0.001, "float evaluation (6e-8 x |p| <= 1.2e-6 m) over the normal offset h = 1e-3 m turns normals by <= 2.4e-3 rad, "
                "colour by < 1/255; both stop within eps of the surface; what exceeds 5/255 is a tie between objects or a shadow edge "
                "a relaxed step crosses differently: at most 0.1% of pixels (Filament's criterion)", 5 / 255)
def opt_depth(eps=EPS, extent=20.0):
    ft = extent * 9.5e-7
    return tol(0.001, f"both stop from outside with f/L < eps = {eps:g} m, so |dt| <= eps / cos(theta) <= 20 eps for cos(theta) >= 0.05, "
               f"plus the float t error 8 ulp x {extent:g} m = {ft:.2g} m; pixels past that are grazing: at most 0.1%", 20 * eps + ft)

OPT_DEPTH = opt_depth()

def mesh_depth(size):
    d = 1e-3 * size
    return tol(0.002, f"tessellation within delta = 1e-3 x size = {d:.2g} m of the surface, the tracer within eps: "
               f"|dt| <= (delta + eps) / cos(theta), 20 x for cos(theta) >= 0.05; pixels past that are grazing: at most 0.2%", 20 * (d + EPS) + FLOAT_T)

def mesh_color(frac=0.005):
    return tol(frac, "interpolated corner normals of a tessellation with relative sagitta 1e-3 turn by <= (2 pi / M)^2 / 8 ~ 1e-3 rad; "
               "8-bit output adds 0.5/255; beyond 5/255 only at creases, where the SDF's tetrahedron normal blends over h: "
               f"at most {frac * 100:.1f}% of pixels", 5 / 255)

RASTER_COLOR = mesh_color(0.01)

def mesh_normal(curvature=10.0, h=H_N):
    t = h * curvature
    dphi = 2 * math.acos(1 - 1e-3)
    return tol(0.001, f"the reference's tetrahedron normal is off by up to h x curvature = {t:.2g} rad (measured: up to 1.0 h/r on "
               f"spheres); the oracle's interpolated corner normal lies between its vertices' normals, which are exact at the vertices, "
               f"and the true normal turns by at most the segment angle 2 acos(1 - 1e-3) = {dphi:.3g} rad across a facet "
               "(measured mean on the capsule 9.3e-3 rad); edges and creases are excluded like silhouettes", t + dphi)

OPT_NORMAL = tol(0.001, "float taps: f rounded by 8 ulp of |p| <= 6 m (2.9e-6 m) over h = 1e-3 m gives 2.9e-3 rad; the hit points differ "
                 "by <= eps along the ray, turning the normal by eps x curvature <= 1e-4 / 0.1 = 1e-3 rad: 4e-3 rad, except at ties between objects", 4e-3)


def add(cid, desc, sc, metric, against, tols, suites=None, golden=None, skip=None, spheres=None, inputs_extra=None):
    inputs = dict(inputs_extra or {})
    if spheres:
        inputs.update(spheres)
    else:
        inputs["scene"] = sc
    if golden:
        inputs["golden"] = golden
    if skip:
        inputs["skip"] = skip
    c = {"id": cid, "capability": "render", "description": desc, "metric": metric, "against": against,
         "inputs": inputs, "tolerance": tols}
    if suites:
        c["suites"] = suites
    cases.append(c)

def standard(name, desc, sc, size=1.5, mesh_oracles=True, suites=None, eps=EPS, extent=20.0, curvature=10.0, h=H_N, skip=None):
    """optimized vs reference (colour, depth); the oracles vs reference; optimized vs embree."""
    t_c = {"optimized": OPT_COLOR}
    t_d = {"optimized": opt_depth(eps, extent)}
    if mesh_oracles:
        t_c.update({"embree": mesh_color(), "embree-mesh": mesh_color(), "osmesa": RASTER_COLOR})
        t_d.update({"embree": mesh_depth(size), "embree-mesh": mesh_depth(size), "osmesa": mesh_depth(size)})
    add(f"render.{name}.color", desc + ": colour against the reference", sc, "color_difference", "reference", t_c, suites, skip=skip)
    add(f"render.{name}.depth", desc + ": depth and hit/miss against the reference", sc, "depth_difference", "reference", t_d, suites, skip=skip)
    t_n = {"optimized": OPT_NORMAL}
    if mesh_oracles:
        t_n.update({"embree": mesh_normal(curvature, h), "embree-mesh": mesh_normal(curvature, h), "osmesa": mesh_normal(curvature, h)})
    add(f"render.{name}.normal", desc + ": normals against the reference's tetrahedron normals", sc, "normal_angle", "reference", t_n, suites, skip=skip)
    if mesh_oracles:
        add(f"render.{name}.embree", desc + ": depth and hit/miss against Embree's hits", sc, "depth_difference", "embree",
            {"optimized": mesh_depth(size), "reference": mesh_depth(size)}, suites)

# The largest curvature of each primitive (1/m): the tetrahedron normal's error scales with it.
CURV = {"sphere": 1 / 0.7, "box": 0, "round_box": 1 / 0.12, "torus": 1 / 0.2, "capsule": 1 / 0.25, "capped_cylinder": 1 / 0.45,
        "capped_cone": 1 / 0.2, "ellipsoid": 0.8 / 0.45 ** 2, "octahedron": 0}
for name, prim in PRIMS.items():
    p = dict(prim)
    p.update(col([0.85, 0.45, 0.25]))
    standard(f"primitive.{name}", f"a {name} alone", scene(p), 1.5, curvature=CURV[name])

standard("primitive.plane_grazing", "a ground plane seen at grazing angles (eye 5 cm above it) and a sphere",
         scene(u({"shape": "plane", "normal": [0, 1, 0], "offset": 0}, {"shape": "sphere", "radius": 0.3, "translate": [0, 0.3, 2]}),
               eye=(0, 0.05, -1), target=(0, 0.04, 3), render={"max_distance": 40}), 0.6)
for name, sdf in CSG.items():
    why = f"the level-set mesh oracles are checked by render.{name}.mesh_* (away from creases)"
    standard(name, name.replace("_", " "), scene(sdf), 1.5, mesh_oracles=False,
             skip={"embree": why, "embree-mesh": why, "osmesa": why})

# The same CSG scenes through the mesh oracles: OpenVDB's level-set mesh of each object
# (oracles/openvdb/level_set.h, voxel h = the object's largest extent / 256), compared away from
# silhouettes and creases (exclude_creases). The bound: vertices lie on the surface; an edge joins
# points of neighbouring voxels (<= 3h apart) each moved <= sqrt(3) h by the projection, so
# l <= (3 + 2 sqrt 3) h = 6.5 h; where the surface is smooth with curvature <= kappa, a triangle
# strays by <= (l/2) tan(l kappa / 2).
VOX = 256
# (largest object extent, m; largest curvature away from creases, 1/m; single colour?)
CSG_MESH = {"csg_subtraction": (1.2, 1 / 0.75, True), "csg_intersection": (1.6, 1 / 0.8, True),
            "csg_smooth": (1.0, 1 / 0.1, False), "csg_offsets": (1.0, 1 / 0.1, True),
            "displaced_sphere": (1.52, 0.06 * 14 ** 2 + 1 / 0.7, True), "csg_mask": (1.0, 1 / 0.25, True)}
MESH_ONLY = {"optimized": "these cases check the mesh oracles; the optimized renderer meets the reference in the scene's own cases"}
for name, (extent, kappa, one_colour) in CSG_MESH.items():
    hv = extent / VOX
    l = 6.5 * hv
    delta = 0.5 * l * math.tan(min(1.5, 0.5 * l * kappa))
    sc = dict(scene(CSG[name]))
    d = tol(0.002, f"level-set mesh, voxel h = {extent:g} m / {VOX} = {hv:.3g} m, edges l <= 6.5 h = {l:.3g} m, curvature <= {kappa:.3g}/m: "
            f"triangles within delta = (l/2) tan(l kappa/2) = {delta:.2g} m of the surface away from creases; the tracer within eps: "
            f"|dt| <= (delta + eps) / cos(theta), 20 x for cos(theta) >= 0.05; pixels past that are grazing: at most 0.2%",
            20 * (delta + EPS) + FLOAT_T)
    add(f"render.{name}.mesh_depth", f"{name.replace('_', ' ')}: the level-set mesh oracles' depth against the reference, away from creases",
        sc, "depth_difference", "reference", {"embree": d, "embree-mesh": d, "osmesa": d}, skip=MESH_ONLY, inputs_extra={"exclude_creases": True})
    add(f"render.{name}.mesh_embree", f"{name.replace('_', ' ')}: both tracers' depth against Embree's hits on the level-set mesh, away from creases",
        sc, "depth_difference", "embree", {"reference": d, "optimized": d}, inputs_extra={"exclude_creases": True})
    dphi = min(1.5, l * kappa)
    n = tol(0.002, f"the reference's tetrahedron normal is off by <= h_n x curvature = {H_N * kappa:.2g} rad; the mesh's interpolated "
            f"corner normals by <= the turn across a facet, l kappa = {dphi:.2g} rad; creases excluded", H_N * kappa + dphi)
    add(f"render.{name}.mesh_normal", f"{name.replace('_', ' ')}: the level-set mesh oracles' normals against the reference",
        sc, "normal_angle", "reference", {"embree": n, "embree-mesh": n, "osmesa": n}, skip=MESH_ONLY)
    if one_colour:
        c = tol(0.01, f"Lambert and Blinn-Phong turn by at most the normal's error ({H_N * kappa + dphi:.2g} rad) times the lights' "
                "intensity; beyond 5/255 only where the curvature is largest: at most 1% of pixels", 5 / 255)
        add(f"render.{name}.mesh_color", f"{name.replace('_', ' ')}: the level-set mesh oracles' colour against the reference, away from creases",
            sc, "color_difference", "reference", {"embree": c, "embree-mesh": c, "osmesa": c}, skip=MESH_ONLY, inputs_extra={"exclude_creases": True})

standard("thin_plate", "a plate 4 mm thick, seen nearly edge-on", scene({"shape": "box", "half_extents": [0.8, 0.002, 0.6], "rotate_deg": [8, 20, 0], **col([0.4, 0.7, 0.9])},
                                                                          eye=(0, 0.4, -2.5)), 1.6)
standard("far_object", "a sphere of radius 1 m at 60 m",
         scene({"shape": "sphere", "radius": 1.0, "translate": [0, 0, 60]}, eye=(0, 0, -3), target=(0, 0, 60), fov=10), 2.0)
standard("close_object", "a sphere of radius 5 cm, 10 cm from the eye",
         scene({"shape": "sphere", "radius": 0.05}, eye=(0, 0, -0.1), target=(0, 0, 0), fov=60), 0.1, curvature=20)
standard("huge_scale", "a sphere of radius 1 km seen from 3 km (eps 1 cm)",
         scene({"shape": "sphere", "radius": 1000.0}, eye=(0, 500, -3000), target=(0, 0, 0),
               lights=[light(intensity=0.9)], render={"hit_epsilon": 1e-2, "max_distance": 1e4, "normal_epsilon": 1.0}), 2000,
         eps=1e-2, extent=4000.0, curvature=1e-3, h=1.0)
standard("tiny_scale", "a sphere of radius 1 mm seen from 4 mm (eps 1e-7 m)",
         scene({"shape": "sphere", "radius": 1e-3}, eye=(0, 1e-3, -4e-3), target=(0, 0, 0),
               lights=[light(intensity=0.9)], render={"hit_epsilon": 1e-7, "max_distance": 1.0, "normal_epsilon": 1e-6}), 2e-3,
         eps=1e-7, extent=5e-3, curvature=1e3, h=1e-6)
# A camera inside a solid: every ray hits at t = 0 (the oracles see the far wall: not comparable).
add("render.inside.depth", "the eye inside a sphere: every ray starts inside and hits at t = 0", scene({"shape": "sphere", "radius": 2.0}, eye=(0, 0, -0.5)),
    "depth_difference", "reference", {"optimized": tol(0, "t = 0 exactly in both (the inside test at the first step)", 0)})
add("render.inside.color", "the eye inside a sphere: shaded with n = -d", scene({"shape": "sphere", "radius": 2.0}, eye=(0, 0, -0.5)),
    "color_difference", "reference", {"optimized": OPT_COLOR})

mixed = u(GROUND,
          {"shape": "sphere", "radius": 0.5, "translate": [-1.4, -0.3, 0], **col([0.9, 0.2, 0.2])},
          {"shape": "box", "half_extents": [0.35, 0.35, 0.35], "translate": [-0.4, -0.45, 0.3], "rotate_deg": [0, 30, 0], **col([0.2, 0.7, 0.3])},
          {"shape": "torus", "major_radius": 0.35, "minor_radius": 0.12, "translate": [0.5, -0.3, 0], "rotate_deg": [70, 0, 0], **col([0.2, 0.3, 0.9])},
          {"shape": "capped_cone", "half_height": 0.4, "radius_bottom": 0.35, "radius_top": 0.1, "translate": [1.4, -0.4, 0.2], **col([0.9, 0.7, 0.2])})
EYE = (0, 1.2, -4.5)
standard("mixed", "mixed primitives on a ground plane, two lights", scene(mixed, eye=EYE, target=(0, -0.4, 0), size=(160, 90),
                                                                           render={"max_distance": 30}), 1.0)
hard = [light(intensity=0.85, shadow="hard"), light("point", position=[2.5, 3, -2.5], intensity=0.3, shadow="hard")]
standard("mixed.hard_shadows", "mixed primitives, hard shadows from both lights",
         scene(mixed, eye=EYE, target=(0, -0.4, 0), size=(160, 90), lights=hard, render={"max_distance": 30}), 1.0)
soft = [light(intensity=0.85, shadow="soft", softness=10), light("point", position=[2.5, 3, -2.5], intensity=0.3, shadow="soft", softness=24)]
standard("mixed.soft_shadows_ao", "mixed primitives, soft shadows (k 10 and 24) and ambient occlusion",
         scene(mixed, eye=EYE, target=(0, -0.4, 0), size=(160, 90), lights=soft, render={"max_distance": 30, "ambient_occlusion": True}),
         1.0, mesh_oracles=False)
standard("mixed.supersample", "mixed primitives, 3x3 supersampling",
         scene(mixed, eye=EYE, target=(0, -0.4, 0), size=(96, 54), render={"max_distance": 30, "supersample": 3}), 1.0)
standard("mixed.plain_stepping", "mixed primitives with plain sphere tracing in the optimized renderer",
         scene(mixed, eye=EYE, target=(0, -0.4, 0), size=(160, 90), render={"max_distance": 30, "stepping": "sphere"}), 1.0,
         mesh_oracles=False)

# Worlds of random spheres (core/render.h random_spheres_scene): the bracket against Embree's
# analytic spheres at r and r + eps, and the optimized renderer against the reference or Embree.
BR_REF = tol(0, "double tracer, float Embree: Embree's t is within 8 float ulps of t <= 30 m (3e-5 m)", 3e-5)
BR_OPT = tol(0, "float tracer: t summed over <= 64 steps, each rounded at t <= 30 m (1.8e-6 m): 1.2e-4 m; plus Embree's 3e-5 m", 1.5e-4)
for n, suites in ((10, None), (100, None), (1000, ["full"]), (10000, ["full"])):
    sp = {"spheres": n, "seed": 7, "width": 160, "height": 90}
    slow = {"reference": "the reference traces every sphere at every step: too slow at this count (its bracket runs at 10 and 100)"} if n >= 1000 else None
    add(f"render.spheres{n}.bracket", f"{n} random spheres: sphere-traced t between Embree's hits at r + eps and r", None, "depth_bracket",
        "embree", {"reference": BR_REF, "optimized": BR_OPT}, suites, skip=slow, spheres=sp)
    add(f"render.spheres{n}.embree_color", f"{n} random spheres: colour against Embree's shading of the analytic spheres", None,
        "color_difference", "embree", {"optimized": OPT_COLOR, "reference": OPT_COLOR, "embree-mesh": mesh_color(), "osmesa": RASTER_COLOR},
        suites, skip=slow, spheres=sp)
    if n <= 100:
        add(f"render.spheres{n}.color", f"{n} random spheres: colour against the reference", None, "color_difference", "reference",
            {"optimized": OPT_COLOR}, suites, spheres=sp)

# Golden images: the OSMesa raster of three scenes, committed (softmarch conform --update-goldens).
GOLD_C = tol(0.01, "the golden is the raster (tessellation with relative sagitta 1e-3, 8-bit): as the raster against the reference", 5 / 255)
GOLD_SELF = tol(0, "the same Mesa and shader give the same bytes; a Mesa upgrade that changes rounding shows here first", 1 / 255)
for g, sc, size in (("golden_sphere", scene({"shape": "sphere", "radius": 0.7, **col([0.85, 0.45, 0.25])}), 1.5),
                    ("golden_mixed", scene(mixed, eye=EYE, target=(0, -0.4, 0), size=(160, 90), render={"max_distance": 30}), 1.0),
                    ("golden_primitives", scene(u(*[dict(PRIMS[k], translate=[x, 0, 0], **col(c)) for k, x, c in
                                                   (("box", -1.6, [0.2, 0.7, 0.3]), ("torus", 0, [0.2, 0.3, 0.9]), ("capped_cone", 1.6, [0.9, 0.7, 0.2]))]),
                                                eye=(0, 1.5, -5), size=(160, 90)), 1.0)):
    add(f"render.{g}.color", f"{g}: colour against the committed raster golden", sc, "color_difference", "golden",
        {"reference": GOLD_C, "optimized": GOLD_C, "osmesa": GOLD_SELF}, golden=g)
    add(f"render.{g}.depth", f"{g}: depth against the committed raster golden", sc, "depth_difference", "golden",
        {"reference": mesh_depth(size), "optimized": mesh_depth(size),
         "osmesa": tol(0, "the same raster: the depth quantum 1.2e-5 m is the only difference a Mesa upgrade may bring", 2.4e-5)}, golden=g)

os.makedirs("fixtures/conformance/render", exist_ok=True)
with open("fixtures/conformance/render/cases.json", "w") as f:
    json.dump({"cases": cases}, f, indent=1, ensure_ascii=False)
    f.write("\n")
print(len(cases), "render cases")
