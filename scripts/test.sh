#!/usr/bin/env bash
# Builds and runs the whole test suite through ctest. BUILD (default build) names the folder;
# PRESET-like switches: SANITIZE=1 (ASan+UBSan), SIMD=OFF (scalar fallback), WERROR=1.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
build="${BUILD:-build}"
bash scripts/fetch-fixtures.sh "$build"
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE="${BUILD_TYPE:-RelWithDebInfo}" \
  -DSOFTMARCH_SANITIZE="${SANITIZE:-OFF}" -DSOFTMARCH_SIMD="${SIMD:-ON}" -DSOFTMARCH_WERROR="${WERROR:-OFF}" \
  -DSOFTMARCH_CUDA="${CUDA:-AUTO}" -DSOFTMARCH_COVERAGE="${COVERAGE:-OFF}"
cmake --build "$build" --parallel "$(nproc)"
ctest --test-dir "$build" --output-on-failure --parallel "$(nproc)" --timeout 600
