# Bullet's two builds share every symbol name, so they are two libraries and no program links both:
# - softmarch_oracle_bullet, the float build (pkg-config bullet): the btSoftBody peer, linked into
#   the softmarch program, the conformance library and the benchmark;
# - softmarch_oracle_bullet64, the double build (pkg-config bullet-float64): the contact and
#   distance oracle, linked only into its own test program (tests/oracles/bullet64).
# shapes.cpp (SDF primitive -> Bullet shape) is compiled into each with its own btScalar.
add_library(softmarch_oracle_bullet STATIC bullet.cpp soft_body.cpp shapes.cpp)
target_link_libraries(softmarch_oracle_bullet PUBLIC softmarch_core PRIVATE PkgConfig::BULLET)
add_library(softmarch_oracle_bullet64 STATIC contact.cpp shapes.cpp)
target_link_libraries(softmarch_oracle_bullet64 PUBLIC softmarch_core PRIVATE PkgConfig::BULLET64)
