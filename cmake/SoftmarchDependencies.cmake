# Every third-party dependency, found once here. scripts/install-deps.sh installs them by name.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(PNG REQUIRED)
find_package(TBB REQUIRED)
find_package(Threads REQUIRED)
set(CGAL_DO_NOT_WARN_ABOUT_CMAKE_BUILD_TYPE TRUE)  # Debug builds (coverage) are deliberate
find_package(CGAL REQUIRED)          # also brings GMP/MPFR for the exact kernels
include(CGAL_TBB_support)            # CGAL::TBB_support, for the parallel Delaunay oracle
find_package(embree 3 REQUIRED)
find_package(PkgConfig REQUIRED)
# Bullet: the float build (pkg-config "bullet") for the soft-body peer and the float64 build
# ("bullet-float64") for the contact oracle. They have the same symbol names; never link both into
# one binary (oracles/bullet/CMakeLists.txt keeps them in two libraries).
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet)
pkg_check_modules(BULLET64 REQUIRED IMPORTED_TARGET bullet-float64)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
if(SOFTMARCH_BUILD_TESTS)
  find_package(GTest REQUIRED)
  find_package(rapidcheck REQUIRED)
endif()
if(SOFTMARCH_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()
