# Bullet's float build only. Its float64 build shares every symbol name: never link both.
add_library(softmarch_oracle_bullet STATIC bullet.cpp soft_body.cpp)
target_link_libraries(softmarch_oracle_bullet PUBLIC softmarch_core PRIVATE PkgConfig::BULLET)
