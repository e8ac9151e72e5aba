add_library(softmarch_core STATIC
  error.cpp mesh.cpp sdf_node.cpp scene.cpp json_util.cpp backend.cpp tessellate.cpp
  io/text_reader.cpp io/atomic.cpp io/xyz.cpp io/surface.cpp io/tetgen.cpp io/vtk.cpp io/png.cpp io/pfm.cpp)
target_include_directories(softmarch_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(softmarch_core
  PUBLIC Eigen3::Eigen softmarch_flags
  PRIVATE nlohmann_json::nlohmann_json PNG::PNG CGAL::CGAL)
# nlohmann-json is used by the .cpp files that include core/json_util.h or core/scene_json.h.
target_link_libraries(softmarch_core INTERFACE nlohmann_json::nlohmann_json)
