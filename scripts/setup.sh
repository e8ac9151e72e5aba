#!/usr/bin/env bash
# The main job, from a fresh clone: install what is missing, build, and run `softmarch conform`
# on the built-in suite (its table on stdout, its report in build/report/).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/fetch-fixtures.sh build
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo
cmake --build build --parallel "$(nproc)"
./build/apps/softmarch conform --suite "${SUITE:-quick}" --report build/report
