# optimized/cpu: float SIMD (or its scalar fallback) and TBB threads. optimized/cuda: built when
# nvcc is found (SOFTMARCH_CUDA=AUTO), registered only when a GPU is present at run time.
add_library(softmarch_optimized STATIC cpu/sdf_program.cpp cpu/backend.cpp cpu/delaunay.cpp cpu/xpbd.cpp cpu/body_contact.cpp cpu/raymarch.cpp)
target_link_libraries(softmarch_optimized PUBLIC softmarch_core softmarch_reference PRIVATE softmarch_simd TBB::tbb)

if(SOFTMARCH_HAVE_CUDA)
  add_subdirectory(cuda)
endif()
# The Delaunay inner loops (filters inlined into the cavity search) gain from -O3's inlining and
# unrolling over the default -O2 (measured in bench_delaunay; docs/delaunay.md).
# -O3 also makes GCC 12 warn about a null dereference inside std::vector's construction it
# inlines there (a false positive: the pointers come from the vector itself).
set_source_files_properties(cpu/delaunay.cpp PROPERTIES COMPILE_OPTIONS "-O3;-Wno-null-dereference")
set_source_files_properties(cpu/xpbd.cpp cpu/body_contact.cpp PROPERTIES COMPILE_OPTIONS "-O3")
set_source_files_properties(cpu/raymarch.cpp PROPERTIES COMPILE_OPTIONS "-O3")
