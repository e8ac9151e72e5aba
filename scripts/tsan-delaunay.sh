#!/usr/bin/env bash
# Builds tests/optimized/delaunay_tsan_main.cpp with ThreadSanitizer (the optimized Delaunay and
# what it needs, compiled from source; TBB kept to one thread, since it is not instrumented) and
# runs it: the parallel insertion's workers share the tet array without locks (the region rule in
# optimized/cpu/delaunay.cpp), and this is the check that they never race. About a minute.
#   bash scripts/tsan-delaunay.sh [BUILD_DIR]     (BUILD_DIR holds core/libsoftmarch_core.a; default build)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
g++ -std=c++20 -O1 -g -fsanitize=thread -ffp-contract=off -I. -I/usr/include/eigen3 \
  tests/optimized/delaunay_tsan_main.cpp optimized/cpu/delaunay.cpp reference/delaunay/predicates.cpp \
  conformance/point_sets.cpp core/delaunay.cpp "$build/core/libsoftmarch_core.a" -ltbb -o "$out/drv"
TSAN_OPTIONS="halt_on_error=1 exitcode=66" "$out/drv"
