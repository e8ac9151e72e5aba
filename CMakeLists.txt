cmake_minimum_required(VERSION 3.25)
project(softmarch VERSION 0.1.0 LANGUAGES CXX)

# ---------------------------------------------------------------------------------------------
# Options
# ---------------------------------------------------------------------------------------------
set(SOFTMARCH_CUDA "AUTO" CACHE STRING "Build the CUDA backend: AUTO (when nvcc is found), ON, OFF")
set_property(CACHE SOFTMARCH_CUDA PROPERTY STRINGS AUTO ON OFF)
option(SOFTMARCH_SIMD "Use explicit SIMD (AVX2) in optimized/; OFF builds the scalar fallback" ON)
option(SOFTMARCH_COVERAGE "Instrument for coverage and add the 'coverage' target (lcov HTML)" OFF)
option(SOFTMARCH_WERROR "Treat warnings as errors (CI turns this on)" OFF)
option(SOFTMARCH_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SOFTMARCH_BUILD_TESTS "Build the test suite" ON)
option(SOFTMARCH_BUILD_BENCH "Build the Google Benchmark programs" ON)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_CUDA_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

include(cmake/SoftmarchCompiler.cmake)
include(cmake/SoftmarchDependencies.cmake)

# ---------------------------------------------------------------------------------------------
# CUDA: AUTO turns it on when nvcc exists; the rest of the build never needs it.
# ---------------------------------------------------------------------------------------------
set(SOFTMARCH_HAVE_CUDA OFF)
if(NOT SOFTMARCH_CUDA STREQUAL "OFF")
  include(CheckLanguage)
  if(NOT CMAKE_CUDA_COMPILER)
    find_program(SOFTMARCH_NVCC nvcc HINTS /usr/local/cuda/bin ENV CUDA_HOME PATH_SUFFIXES bin)
    if(SOFTMARCH_NVCC)
      set(CMAKE_CUDA_COMPILER "${SOFTMARCH_NVCC}")
    endif()
  endif()
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      # No GPU on the build machine, so "native" cannot be used: build for the data-centre
      # generations the project is checked on (A100 = 80, H100/H200 = 90) plus PTX for newer.
      set(CMAKE_CUDA_ARCHITECTURES 80 90)
    endif()
    enable_language(CUDA)
    set(SOFTMARCH_HAVE_CUDA ON)
  elseif(SOFTMARCH_CUDA STREQUAL "ON")
    message(FATAL_ERROR "SOFTMARCH_CUDA=ON but no CUDA compiler (nvcc) was found")
  endif()
endif()
message(STATUS "softmarch: CUDA backend ${SOFTMARCH_HAVE_CUDA}, SIMD ${SOFTMARCH_SIMD}, "
               "sanitizers ${SOFTMARCH_SANITIZE}, coverage ${SOFTMARCH_COVERAGE}")

# Where the fixture meshes from Debian's libcgal-demo are unpacked (scripts/fetch-fixtures.sh).
set(SOFTMARCH_CGAL_DATA_DIR "${CMAKE_BINARY_DIR}/cgal-data" CACHE PATH "Unpacked libcgal-demo data")
set(SOFTMARCH_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "The project's shared/ folder (anchors)")

add_subdirectory(core)
add_subdirectory(reference)
add_subdirectory(optimized)
add_subdirectory(oracles)
add_subdirectory(conformance)
add_subdirectory(apps)
if(SOFTMARCH_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(SOFTMARCH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

include(cmake/SoftmarchCoverage.cmake)
