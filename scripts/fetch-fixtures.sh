#!/usr/bin/env bash
# Unpacks the real meshes used as fixtures from Debian's libcgal-demo package (its data.tar.gz)
# into BUILD/cgal-data. Nothing is copied into the repository.
set -euo pipefail
build="${1:-build}"
tarball=""
for t in /usr/share/doc/libcgal-demo/data.tar.gz /usr/share/doc/libcgal-dev/data.tar.gz; do
  if [ -f "$t" ]; then tarball="$t"; break; fi
done
if [ -z "$tarball" ]; then
  echo "fetch-fixtures: libcgal-demo's data.tar.gz not found (run scripts/install-deps.sh)" >&2
  exit 2
fi
mkdir -p "$build/cgal-data"
if [ ! -f "$build/cgal-data/.unpacked" ]; then
  tar -xzf "$tarball" -C "$build/cgal-data" data/meshes data/points_3
  touch "$build/cgal-data/.unpacked"
fi
echo "fetch-fixtures: $(find "$build/cgal-data/data" -type f | wc -l) files in $build/cgal-data/data"
