# OpenVDB (Debian libopenvdb-dev): its headers are heavy, so they stay in level_set.cpp.
find_path(OPENVDB_INCLUDE_DIR openvdb/openvdb.h REQUIRED)
find_library(OPENVDB_LIBRARY openvdb REQUIRED)
find_library(IMATH_LIBRARY NAMES Imath-3_1 Imath REQUIRED)
add_library(softmarch_oracle_openvdb STATIC level_set.cpp)
target_include_directories(softmarch_oracle_openvdb PRIVATE ${OPENVDB_INCLUDE_DIR})
target_link_libraries(softmarch_oracle_openvdb PUBLIC softmarch_core
                      PRIVATE softmarch_reference ${OPENVDB_LIBRARY} ${IMATH_LIBRARY} TBB::tbb)
