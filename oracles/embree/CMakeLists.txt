add_library(softmarch_oracle_embree STATIC embree.cpp render.cpp)
target_link_libraries(softmarch_oracle_embree PUBLIC softmarch_core PRIVATE softmarch_reference embree TBB::tbb)
