# reference/: one algorithm per file, double precision, readable. Later capabilities (delaunay,
# tetra, xpbd, raymarch) add their folders here.
add_library(softmarch_reference STATIC
  sdf/primitives.cpp sdf/evaluate.cpp sdf/analysis.cpp sdf/backend.cpp)
target_link_libraries(softmarch_reference PUBLIC softmarch_core)
