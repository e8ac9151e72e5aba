#!/usr/bin/env python3
"""Random scenes through `softmarch simulate`, every backend, to find inputs it mishandles.

    python3 scripts/fuzz-simulate.py [--softmarch build/apps/softmarch] [--seed 1] [--cases 200]
                                     [--frames 3] [--out /tmp/softmarch-fuzz]

Each case is a scene of one to three coarse bunnies with keys drawn from ordinary and extreme
values (0, subnormals, 1e-300 ... 1e308, negatives), optional pins, an attachment, an SDF
primitive, and physics keys; it is run on the reference, optimized and bullet backends. A line is
printed for each run that
  - crashed or hung (an exit code other than 0, 1 and 2, or past 60 s): always a bug;
  - exited 0 with a NaN or an infinity in diagnostics.csv: a silent wrong answer, a bug;
  - exited 1 (numerical failure): a bug where the input is sound, or where the reference stepped
    the same scene (compare the backends' lines).
Refusals (exit code 2) are not printed. The scenes stay in --out, named by seed and case, for
`softmarch simulate` to replay. Findings so far are named tests (docs/xpbd.md, "found by a
random-scene fuzzer"). Python's standard library only.
"""
import argparse
import json
import os
import random
import shutil
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MESH = os.path.join(ROOT, "fixtures", "bodies", "bunny-coarse.node")
EXTREMES = [0, 1e-320, 1e-300, 1e-30, 1e-9, 1e-6, 1e-3, 0.5, 1, 2, 10, 1e3, 1e6, 1e9, 1e20, 1e30, 1e100, 1e300, 1e308,
            -1, -1e-9, -1e308]
SDFS = [{"shape": "sphere", "radius": 1}, {"shape": "box", "half_extents": [1, 0.2, 1]},
        {"shape": "plane", "normal": [0, 1, 0], "offset": 0}, {"shape": "capsule", "radius": 0.2, "height": 1},
        {"shape": "cylinder", "radius": 0.5, "height": 0.2}, {"shape": "torus", "major_radius": 1, "minor_radius": 0.2}]


def number(rng):
    return rng.choice(EXTREMES) if rng.random() < 0.5 else rng.uniform(-3, 3)


def vector(rng):
    return [number(rng) if rng.random() < 0.3 else rng.uniform(-2, 2) for _ in range(3)]


def body(rng):
    b = {"mesh": MESH, "translate": [rng.uniform(-1, 1), rng.uniform(0, 2), rng.uniform(-1, 1)]}
    for key in ["density", "edge_compliance", "volume_compliance", "scale"]:
        if rng.random() < 0.3:
            b[key] = abs(number(rng)) if rng.random() < 0.8 else number(rng)
    if rng.random() < 0.3:
        b["velocity"] = vector(rng)
    if rng.random() < 0.2:
        b["rotate_deg"] = vector(rng)
    if rng.random() < 0.2:
        b["friction"] = {"static": abs(number(rng)), "dynamic": abs(number(rng))}
    if rng.random() < 0.2:
        b["young_modulus"] = abs(number(rng))
        b["poisson_ratio"] = rng.choice([0, 0.3, 0.49, 0.4999999])
    if rng.random() < 0.2:
        b["pin"] = {"vertices": [0, 1], "velocity": vector(rng)} if rng.random() < 0.5 else [0]
    return b


def scene(rng):
    s = {"bodies": [body(rng) for _ in range(rng.choice([1, 1, 2, 3]))]}
    ph = {}
    if rng.random() < 0.5:
        ph["substeps"] = rng.choice([1, 2, 10, 100, 1000])
    if rng.random() < 0.3:
        ph["iterations"] = rng.choice([1, 2, 5, 50])
    if rng.random() < 0.3:
        ph["dt"] = abs(number(rng)) or 0.01
    if rng.random() < 0.3:
        ph["gravity"] = vector(rng)
    if rng.random() < 0.5:
        ph["ground"] = {"height": rng.choice([0, -1, 1, 0.5])}
    if rng.random() < 0.3:
        ph["damping"] = abs(number(rng))
    if rng.random() < 0.3:
        ph["body_contacts"] = True
    if rng.random() < 0.2:
        ph["sleep"] = {"speed": abs(number(rng)), "frames": rng.choice([1, 5, 30])}
    if ph:
        s["physics"] = ph
    if rng.random() < 0.4:
        sdf = dict(rng.choice(SDFS))
        if rng.random() < 0.3:
            sdf["translate"] = vector(rng)
        s["sdf"] = sdf
    if len(s["bodies"]) > 1 and rng.random() < 0.3:
        s["bodies"][1].update({"attach": {"to": 0, "box": {"min": [-9, -9, -9], "max": [9, 9, 9]}, "compliance": abs(number(rng))},
                               "translate": s["bodies"][0]["translate"], "scale": 0.3})
    return s


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--softmarch", default=os.path.join(ROOT, "build", "apps", "softmarch"))
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--cases", type=int, default=200)
    ap.add_argument("--frames", type=int, default=3)
    ap.add_argument("--out", default="/tmp/softmarch-fuzz")
    a = ap.parse_args()
    if not os.path.exists(a.softmarch):
        sys.exit(f"fuzz-simulate: no {a.softmarch}; build first (README) or pass --softmarch")
    os.makedirs(a.out, exist_ok=True)
    rng = random.Random(a.seed)
    print(f"fuzz-simulate: seed {a.seed}, {a.cases} cases, {a.frames} frames, scenes in {a.out}", flush=True)
    found = 0
    for i in range(a.cases):
        path = os.path.join(a.out, f"s{a.seed}_{i}.json")
        with open(path, "w") as f:
            json.dump(scene(rng), f)
        for impl in ["reference", "optimized", "bullet"]:
            out = os.path.join(a.out, "run")
            shutil.rmtree(out, ignore_errors=True)
            try:
                p = subprocess.run([a.softmarch, "simulate", path, "--frames", str(a.frames), "--out", out, "--impl", impl],
                                   capture_output=True, text=True, timeout=60)
                rc, err = p.returncode, p.stderr.strip()
            except subprocess.TimeoutExpired:
                rc, err = "timeout", ""
            silent_nan = False
            csv = os.path.join(out, "diagnostics.csv")
            if rc == 0 and os.path.exists(csv):
                with open(csv) as f:
                    text = f.read().lower()
                silent_nan = "nan" in text or "inf" in text
            if rc not in (0, 2) or silent_nan:
                found += 1
                last = err.splitlines()[-1][:240] if err else ""
                print(f"{path} {impl}: exit {rc}{' with NaN/inf in diagnostics.csv' if silent_nan else ''}: {last}", flush=True)
    print(f"fuzz-simulate: {found} runs to look at", flush=True)


if __name__ == "__main__":
    main()
