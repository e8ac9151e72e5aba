add_library(softmarch_oracle_osmesa STATIC osmesa.cpp render.cpp)
target_link_libraries(softmarch_oracle_osmesa PUBLIC softmarch_core PRIVATE PkgConfig::OSMESA)
