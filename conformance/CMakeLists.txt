add_library(softmarch_conformance STATIC cases.cpp truth.cpp runner.cpp report.cpp register_all.cpp render_runner.cpp
  point_sets.cpp delaunay_runner.cpp simulate_runner.cpp)
target_link_libraries(softmarch_conformance
  PUBLIC softmarch_core softmarch_reference softmarch_optimized softmarch_oracle_cgal
         softmarch_oracle_embree softmarch_oracle_bullet softmarch_oracle_osmesa)
target_compile_definitions(softmarch_conformance PRIVATE SOFTMARCH_FIXTURES_DIR="${PROJECT_SOURCE_DIR}/fixtures")
if(SOFTMARCH_HAVE_CUDA)
  target_link_libraries(softmarch_conformance PUBLIC softmarch_cuda)
  target_compile_definitions(softmarch_conformance PRIVATE SOFTMARCH_HAVE_CUDA=1)
endif()
