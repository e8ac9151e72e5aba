#!/usr/bin/env bash
# softmarch tetra against Debian's TetGen (tetgen -pq: constrained, quality 2.0) on the same
# surfaces, side by side in one run: wall time, peak memory, tets, and softmarch's quality summary.
# TetGen's own quality line is printed as it reports it. Usage: bash scripts/bench-tetra.sh [BUILD]
set -euo pipefail
BUILD=${1:-build}
SM="$BUILD/apps/softmarch"
MESHES="$BUILD/cgal-data/data/meshes"
command -v tetgen >/dev/null || { echo "bench-tetra: tetgen is not installed (scripts/install-deps.sh)"; exit 2; }
[ -x "$SM" ] || { echo "bench-tetra: build softmarch first ($SM)"; exit 2; }
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
run() {  # name, surface, extra softmarch options
  local name=$1 surface=$2; shift 2
  echo "== $name ($(basename "$surface"))"
  for impl in optimized reference; do
    /usr/bin/time -f "   softmarch tetra --impl $impl: %e s wall, %M KB peak" \
      "$SM" tetra "$surface" -o "$OUT/$name-$impl" --impl "$impl" --surface-out "$OUT/$name-$impl.surface.off" "$@" > "$OUT/$name-$impl.log" 2> "$OUT/$name-$impl.time" || {
      cat "$OUT/$name-$impl.time"; continue; }
    grep -E "^(tets|quality|boundary|repair):" "$OUT/$name-$impl.log" | sed 's/^/     /'
    tail -1 "$OUT/$name-$impl.time"
  done
  # TetGen gets the surface softmarch meshed (after its repairs: merged duplicates, filled holes,
  # removed self-intersections), written by --surface-out, so both start from the same surface.
  if [ -f "$OUT/$name-optimized.surface.off" ]; then
    cp "$OUT/$name-optimized.surface.off" "$OUT/$name.off"
  else
    cp "$surface" "$OUT/$name.off"
  fi
  /usr/bin/time -f "   tetgen -pqQ: %e s wall, %M KB peak" tetgen -pqQ "$OUT/$name.off" > "$OUT/$name-tetgen.log" 2> "$OUT/$name-tetgen.time" || true
  if [ -f "$OUT/$name.1.ele" ]; then
    echo "     tets: $(head -1 "$OUT/$name.1.ele" | awk '{print $1}') ($(head -1 "$OUT/$name.1.node" | awk '{print $1}') vertices)"
  else
    echo "     tetgen failed:"; tail -3 "$OUT/$name-tetgen.log" | sed 's/^/     /'
  fi
  tail -1 "$OUT/$name-tetgen.time"
}
run bunny "$MESHES/bunny00.off"
# libcgal-demo's ChineseDragon has 2 holes and 38 self-intersecting triangle pairs: softmarch fills
# the holes and removes the intersections (CGAL's experimental remove_self_intersections), and
# TetGen gets the repaired surface softmarch wrote (OUT.surface.off), so both mesh the same dragon.
run dragon "$MESHES/ChineseDragon-10kv.off" --fill-holes 8 --repair-self-intersections
run elephant "$MESHES/elephant.off"
