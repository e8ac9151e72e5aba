#!/usr/bin/env bash
# Makes the soft-body bunnies from libcgal-demo's bunny00.off with softmarch's own pipeline:
#   fixtures/bodies/bunny-coarse.{node,ele,face}  (committed; 349 vertices, 1348 tets)
#   BUILD/fixtures/bunny-fine.{node,ele,face,vtk}  (>= 20k tets; not committed, made on demand)
# usage: scripts/make-bunny-fixtures.sh [BUILD_DIR]   (default build; needs the data unpacked there)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build}"
sm="$build/apps/softmarch"
src="$build/cgal-data/data/meshes/bunny00.off"
[ -x "$sm" ] || { echo "no $sm: build first" >&2; exit 2; }
[ -f "$src" ] || { echo "no $src: run scripts/fetch-fixtures.sh" >&2; exit 2; }
tmp="$(mktemp -d)"; trap 'rm -rf "$tmp"' EXIT
"$sm" tetra "$src" -o "$tmp/bunny-coarse" --surface-vertices 250 --interior-resolution 10
cp "$tmp"/bunny-coarse.{node,ele,face} "$root/fixtures/bodies/"
mkdir -p "$build/fixtures"
"$sm" tetra "$src" -o "$build/fixtures/bunny-fine" --surface-vertices 4000 --interior-resolution 22
