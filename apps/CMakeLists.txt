add_executable(softmarch main.cpp cmd_delaunay.cpp cmd_tetra.cpp cmd_simulate.cpp cmd_render.cpp)
target_link_libraries(softmarch PRIVATE softmarch_conformance)
target_compile_definitions(softmarch PRIVATE
  SOFTMARCH_DEFAULT_CASES="${PROJECT_SOURCE_DIR}/fixtures/conformance"
  SOFTMARCH_DEFAULT_REPORT="${PROJECT_BINARY_DIR}/report")
