# reference/: one algorithm per file, double precision, readable. Later capabilities (delaunay,
# tetra, xpbd, raymarch) add their folders here.
add_library(softmarch_reference STATIC
  sdf/primitives.cpp sdf/evaluate.cpp sdf/analysis.cpp sdf/backend.cpp
  delaunay/predicates.cpp delaunay/delaunay.cpp tetra/tetra.cpp xpbd/xpbd.cpp xpbd/direct.cpp xpbd/body_contact.cpp raymarch/raymarch.cpp)
target_link_libraries(softmarch_reference PUBLIC softmarch_core)
# GCC 12's -Wstringop-overread misfires inside boost::container::small_vector's copy (a region
# size it cannot prove); the expansions never read past their length.
set_source_files_properties(delaunay/predicates.cpp PROPERTIES COMPILE_OPTIONS -Wno-stringop-overread)
