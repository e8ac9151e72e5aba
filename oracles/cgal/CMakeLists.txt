# CGAL stays inside this folder's .cpp files; nothing outside includes a CGAL header.
add_library(softmarch_oracle_cgal STATIC mesh_oracle.cpp sdf_backend.cpp)
target_link_libraries(softmarch_oracle_cgal PUBLIC softmarch_core PRIVATE CGAL::CGAL)
