# core: the vocabulary, the formats and the backend interface. CGAL is used privately, only by
# io/surface.cpp (its polygon-soup readers); nlohmann-json is public because core/json_util.h and
# core/scene_json.h (included by the conformance case loader) expose it.
add_library(softmarch_core STATIC
  error.cpp mesh.cpp sdf_node.cpp scene.cpp render.cpp image_compare.cpp json_util.cpp backend.cpp delaunay.cpp tessellate.cpp xpbd.cpp
  io/text_reader.cpp io/atomic.cpp io/xyz.cpp io/surface.cpp io/tetgen.cpp io/vtk.cpp io/png.cpp io/pfm.cpp)
target_include_directories(softmarch_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(softmarch_core
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json softmarch_flags
  PRIVATE PNG::PNG CGAL::CGAL)
