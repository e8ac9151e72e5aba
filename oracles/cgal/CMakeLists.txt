# CGAL stays inside this folder's .cpp files; nothing outside includes a CGAL header.
add_library(softmarch_oracle_cgal STATIC mesh_oracle.cpp sdf_backend.cpp delaunay.cpp self_intersect.cpp simplify.cpp repair.cpp)
# CGAL::TBB_support (CGAL_LINKED_WITH_TBB) enables Delaunay_triangulation_3's Parallel_tag.
target_link_libraries(softmarch_oracle_cgal PUBLIC softmarch_core PRIVATE CGAL::CGAL CGAL::TBB_support)
# Triangulation_3's inlined internals trip -Wnull-dereference under optimization (CGAL's own code,
# not ours; the pointers are never null there).
set_source_files_properties(delaunay.cpp self_intersect.cpp simplify.cpp repair.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
