#!/usr/bin/env bash
# One command for coverage: instrumented build in build-cov, the tests, an lcov HTML report in
# build-cov/coverage/index.html and the line coverage of core/ and reference/ printed.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/fetch-fixtures.sh build-cov
cmake -S . -B build-cov -G Ninja -DCMAKE_BUILD_TYPE=Debug -DSOFTMARCH_COVERAGE=ON -DSOFTMARCH_CUDA=OFF -DSOFTMARCH_BUILD_BENCH=OFF
cmake --build build-cov --parallel "$(nproc)"
cmake --build build-cov --target coverage
