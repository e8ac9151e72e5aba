# optimized/cpu: float SIMD (or its scalar fallback) and TBB threads. optimized/cuda: built when
# nvcc is found (SOFTMARCH_CUDA=AUTO), registered only when a GPU is present at run time.
add_library(softmarch_optimized STATIC cpu/sdf_program.cpp cpu/backend.cpp cpu/delaunay.cpp)
target_link_libraries(softmarch_optimized PUBLIC softmarch_core softmarch_reference PRIVATE softmarch_simd TBB::tbb)

if(SOFTMARCH_HAVE_CUDA)
  add_subdirectory(cuda)
endif()
