#!/usr/bin/env bash
# Installs every Debian package softmarch builds, tests and reports with, by name.
# Safe to run again: apt-get skips what is present. Needs root (or sudo).
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake ninja-build ccache pkg-config python3
  # core and reference
  libeigen3-dev nlohmann-json3-dev libpng-dev libtbb-dev
  # oracles
  libcgal-dev libgmp-dev libmpfr-dev libboost-dev   # CGAL (header-only, exact kernels need GMP/MPFR)
  libcgal-demo                                      # its data.tar.gz holds the fixture meshes
  libembree-dev                                     # Embree 3
  libbullet-dev                                     # Bullet (float build)
  libosmesa6-dev                                    # OSMesa (llvmpipe)
  libopenvdb-dev                                    # OpenVDB: level-set meshes of CSG for the mesh oracles
  # tests, coverage, benchmarks, plots
  libgtest-dev libgmock-dev librapidcheck-dev lcov libbenchmark-dev gnuplot-nox
  tetgen                                            # the peer in scripts/bench-tetra.sh (TetGen -pq)
)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
