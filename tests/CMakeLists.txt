include(GoogleTest)

# Under the sanitizers: third-party leaks we cannot fix are suppressed by name (tests/lsan.supp).
set(SOFTMARCH_TEST_ENV "")
if(SOFTMARCH_SANITIZE)
  set(SOFTMARCH_TEST_ENV "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp;UBSAN_OPTIONS=print_stacktrace=1")
endif()

# One test program per folder of the source tree; every TEST becomes a ctest entry.
function(softmarch_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES} test_util.cpp)
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main rapidcheck softmarch_flags)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE SOFTMARCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             SOFTMARCH_SHARED_DIR="${SOFTMARCH_SHARED_DIR}"
                                             SOFTMARCH_CGAL_DATA_DIR="${SOFTMARCH_CGAL_DATA_DIR}")
  if(SOFTMARCH_TEST_ENV)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES LABELS ${name} ENVIRONMENT "${SOFTMARCH_TEST_ENV}")
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES LABELS ${name})
  endif()
endfunction()

softmarch_test(test_core
  SOURCES core/io_test.cpp core/scene_test.cpp core/mesh_test.cpp core/tessellate_test.cpp core/fixtures_test.cpp core/xpbd_world_test.cpp core/render_test.cpp
  LIBS softmarch_core)
softmarch_test(test_reference
  SOURCES reference/sdf_test.cpp reference/sdf_properties_test.cpp reference/delaunay_test.cpp reference/tetra_test.cpp reference/xpbd_test.cpp reference/xpbd_direct_test.cpp reference/xpbd_body_contact_test.cpp reference/raymarch_test.cpp
  LIBS softmarch_reference softmarch_conformance)
softmarch_test(test_optimized
  SOURCES optimized/sdf_program_test.cpp optimized/delaunay_test.cpp optimized/xpbd_test.cpp optimized/xpbd_body_contact_test.cpp
          optimized/xpbd_property_test.cpp
          optimized/raymarch_test.cpp
  LIBS softmarch_optimized softmarch_conformance TBB::tbb)
softmarch_test(test_oracles
  SOURCES oracles/oracles_test.cpp oracles/delaunay_oracle_test.cpp oracles/bullet_soft_body_test.cpp oracles/render_oracle_test.cpp
          oracles/level_set_test.cpp
  LIBS softmarch_conformance softmarch_oracle_openvdb)
# Bullet's double build (the contact oracle) cannot share a program with the float build the
# conformance library links: its own program, with the reference SDF only.
softmarch_test(test_oracles_bullet64
  SOURCES oracles/bullet_contact_test.cpp
  LIBS softmarch_oracle_bullet64 softmarch_reference)
softmarch_test(test_conformance
  SOURCES conformance/conformance_test.cpp
  LIBS softmarch_conformance)

# The command line: exit codes and messages.
set(SM $<TARGET_FILE:softmarch>)
add_test(NAME cli.help COMMAND ${SM} --help)
set_tests_properties(cli.help PROPERTIES PASS_REGULAR_EXPRESSION "conform.*render.*simulate.*tetra.*delaunay.*diff.*bench.*report")
add_test(NAME cli.no_args COMMAND ${SM})
set_tests_properties(cli.no_args PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.conform_help COMMAND ${SM} conform --help)
set_tests_properties(cli.conform_help PROPERTIES PASS_REGULAR_EXPRESSION "--suite quick\\|full")
foreach(cmd bench report)
  add_test(NAME cli.${cmd}_not_built COMMAND ${CMAKE_COMMAND} -DCMD=${SM} -DARGS=${cmd}\;--help -DEXPECT_RC=2
           -DEXPECT_OUT=not\ built\ yet -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect.cmake)
endforeach()
add_test(NAME cli.unknown_command COMMAND ${CMAKE_COMMAND} -DCMD=${SM} -DARGS=frobnicate -DEXPECT_RC=2
         -DEXPECT_OUT=unknown\ command -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect.cmake)
add_test(NAME cli.conform_bad_suite COMMAND ${CMAKE_COMMAND} -DCMD=${SM} -DARGS=conform\;--suite\;huge -DEXPECT_RC=2
         -DEXPECT_OUT=expected\ quick\ or\ full -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect.cmake)
add_test(NAME cli.conform_bad_regex COMMAND ${CMAKE_COMMAND} -DCMD=${SM} -DARGS=conform\;--only\;[ -DEXPECT_RC=2
         -DEXPECT_OUT=bad\ regular\ expression -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect.cmake)
add_test(NAME cli.conform_unknown_impl COMMAND ${CMAKE_COMMAND} -DCMD=${SM} -DARGS=conform\;--impl\;nope -DEXPECT_RC=2
         -DEXPECT_OUT=unknown\ backend -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect.cmake)
add_test(NAME cli.conform_missing_cases COMMAND ${CMAKE_COMMAND} -DCMD=${SM} -DARGS=conform\;--cases\;/nonexistent -DEXPECT_RC=2
         -DEXPECT_OUT=does\ not\ exist -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect.cmake)
add_test(NAME cli.conform_bad_case COMMAND ${CMAKE_COMMAND} -DCMD=${SM} -DARGS=conform\;--cases\;${CMAKE_CURRENT_SOURCE_DIR}/apps/bad_cases
         -DEXPECT_RC=2 -DEXPECT_OUT=/cases/0/inputs/sdf/radius -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect.cmake)
add_test(NAME cli.conform_failing_case COMMAND ${CMAKE_COMMAND} -DCMD=${SM}
         -DARGS=conform\;--cases\;${CMAKE_CURRENT_SOURCE_DIR}/apps/failing_cases\;--report\;${CMAKE_CURRENT_BINARY_DIR}/failing-report
         -DEXPECT_RC=1 -DEXPECT_OUT=FAIL -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect.cmake)
add_test(NAME cli.conform_quick_subset COMMAND ${CMAKE_COMMAND} -DCMD=${SM}
         "-DARGS=conform;--only;^sdf\\.sphere\\.(distance|lipschitz|bounds)$;--json;${CMAKE_CURRENT_BINARY_DIR}/sphere.json;--report;${CMAKE_CURRENT_BINARY_DIR}/sphere-report"
         -DEXPECT_RC=0 -DEXPECT_OUT=0\ failed -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect.cmake)

# softmarch delaunay and softmarch tetra.
set(DT ${CMAKE_CURRENT_SOURCE_DIR}/apps/delaunay)
set(TT ${CMAKE_CURRENT_SOURCE_DIR}/apps/tetra)
set(OUT ${CMAKE_CURRENT_BINARY_DIR}/cli_out)
file(MAKE_DIRECTORY ${OUT})
function(softmarch_cli name rc expect)
  add_test(NAME cli.${name} COMMAND ${CMAKE_COMMAND} -DCMD=${SM} "-DARGS=${ARGN}" -DEXPECT_RC=${rc}
           "-DEXPECT_OUT=${expect}" -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect.cmake)
  if(SOFTMARCH_TEST_ENV)  # the sanitizer build: the same suppressions as the test programs
    set_tests_properties(cli.${name} PROPERTIES ENVIRONMENT "${SOFTMARCH_TEST_ENV}")
  endif()
endfunction()
# The same, and the output must not contain `reject`.
function(softmarch_cli_without name rc expect reject)
  add_test(NAME cli.${name} COMMAND ${CMAKE_COMMAND} -DCMD=${SM} "-DARGS=${ARGN}" -DEXPECT_RC=${rc}
           "-DEXPECT_OUT=${expect}" "-DREJECT_OUT=${reject}" -P ${CMAKE_CURRENT_SOURCE_DIR}/apps/expect.cmake)
  if(SOFTMARCH_TEST_ENV)
    set_tests_properties(cli.${name} PROPERTIES ENVIRONMENT "${SOFTMARCH_TEST_ENV}")
  endif()
endfunction()
foreach(impl reference optimized cgal cgal-parallel)
  softmarch_cli(delaunay_cube_${impl} 0 "check (CGAL exact predicates): valid"
                delaunay ${DT}/cube.xyz -o ${OUT}/cube_${impl}.ele --impl ${impl} --check)
endforeach()
softmarch_cli(delaunay_duplicates 0 "10 points, 9 distinct (1 duplicates merged)" delaunay ${DT}/cube.xyz -o ${OUT}/cube.ele)
softmarch_cli(delaunay_coplanar 2 "span only 2 dimension(s): no tetrahedron exists" delaunay ${DT}/coplanar.xyz -o ${OUT}/c.ele)
softmarch_cli(delaunay_nan 2 "nan.xyz:4" delaunay ${DT}/nan.xyz -o ${OUT}/n.ele)
softmarch_cli(delaunay_huge 2 "point 3: z = 1e+40 is outside the range" delaunay ${DT}/huge.xyz -o ${OUT}/h.ele)
softmarch_cli(delaunay_no_output 2 "-o OUT.ele is required" delaunay ${DT}/cube.xyz)
softmarch_cli(delaunay_bad_impl 2 "unknown delaunay backend 'fast'" delaunay ${DT}/cube.xyz -o ${OUT}/x.ele --impl fast)
softmarch_cli(delaunay_missing 2 "no-such.xyz" delaunay ${DT}/no-such.xyz -o ${OUT}/x.ele)
softmarch_cli(delaunay_help 0 "indices refer to the input points in input order" delaunay --help)
softmarch_cli(tetra_cube 0 "volume 1 = 1 x the surface's" tetra ${TT}/cube.off -o ${OUT}/cube --interior-resolution 3)
softmarch_cli(tetra_open 2 "the surface is not closed" tetra ${TT}/open_cube.off -o ${OUT}/open)
softmarch_cli(tetra_crossing 2 "the surface intersects itself" tetra ${TT}/crossing.off -o ${OUT}/crossing)
# Two interpenetrating tetrahedra: CGAL's repair cannot untangle them, and that is said.
softmarch_cli(tetra_crossing_unrepaired 2 "5 pairs of triangles, first 0 and 5 (left after --repair-self-intersections)"
              tetra ${TT}/crossing.off -o ${OUT}/crossing --repair-self-intersections)
softmarch_cli(tetra_bad_quality 2 "--min-quality: expected a number in" tetra ${TT}/cube.off -o ${OUT}/q --min-quality 2)
softmarch_cli(tetra_bad_resolution 2 "--interior-resolution: expected an integer" tetra ${TT}/cube.off -o ${OUT}/q --interior-resolution x)
softmarch_cli(tetra_help 0 "OUT.node, OUT.ele, OUT.face" tetra --help)

# softmarch simulate.
set(ST ${CMAKE_CURRENT_SOURCE_DIR}/apps/simulate)
softmarch_cli(simulate_help 0 "DIR/diagnostics.csv" simulate --help)
softmarch_cli(simulate_drop 0 "wrote ${OUT}/sim/diagnostics.csv, final.node" simulate ${PROJECT_SOURCE_DIR}/fixtures/scenes/bunny-drop.json --frames 10 --out ${OUT}/sim --vtk --vtk-every 5)
softmarch_cli(simulate_drop_optimized 0 "backend optimized" simulate ${PROJECT_SOURCE_DIR}/fixtures/scenes/bunny-drop.json --frames 10 --out ${OUT}/sim-opt --impl optimized)
# A body hung by the 11 vertices of its ears (the scene's "pin" box), on the reference and the optimized backend.
softmarch_cli(simulate_pinned 0 "349 particles (11 pinned), 1949 edges, 1348 tets; 10 frames x 10 substeps x 1 iterations, backend reference" simulate ${PROJECT_SOURCE_DIR}/fixtures/scenes/bunny-hang.json --frames 10 --out ${OUT}/hang)
softmarch_cli(simulate_pinned_optimized 0 "349 particles (11 pinned), 1949 edges, 1348 tets; 10 frames x 10 substeps x 1 iterations, backend optimized" simulate ${PROJECT_SOURCE_DIR}/fixtures/scenes/bunny-hang.json --frames 10 --out ${OUT}/hang-opt --impl optimized)
# The same bunny turned by its ears about the vertical at 2 rad/s (a moving pin group), and a bunny
# shaken by its feet (an oscillating one), on every backend.
foreach(impl reference optimized bullet)
  softmarch_cli(simulate_spin_${impl} 0 "349 particles (11 pinned, 11 of them moving), 1949 edges, 1348 tets; 10 frames x 10 substeps x 1 iterations, backend ${impl}" simulate ${PROJECT_SOURCE_DIR}/fixtures/scenes/bunny-spin.json --frames 10 --out ${OUT}/spin-${impl} --impl ${impl})
endforeach()
foreach(impl reference optimized bullet)
  softmarch_cli(simulate_shake_${impl} 0 "349 particles (35 pinned, 35 of them moving), 1949 edges, 1348 tets; 10 frames x 10 substeps x 1 iterations, backend ${impl}" simulate ${PROJECT_SOURCE_DIR}/fixtures/scenes/bunny-shake.json --frames 10 --out ${OUT}/shake-${impl} --impl ${impl})
endforeach()
# The ears lifted, turned and carried by keyframes, on every backend; keyframes out of order refused.
foreach(impl reference optimized bullet)
  softmarch_cli(simulate_carry_${impl} 0 "349 particles (11 pinned, 11 of them moving), 1949 edges, 1348 tets; 10 frames x 10 substeps x 1 iterations, backend ${impl}" simulate ${PROJECT_SOURCE_DIR}/fixtures/scenes/bunny-carry.json --frames 10 --out ${OUT}/carry-${impl} --impl ${impl})
endforeach()
# A half-size bunny attached by its head to a bunny hung by its ears ("attach"); the Bullet peer
# refuses attachments with its reason; a listed vertex outside the other body is refused.
foreach(impl reference optimized)
  softmarch_cli(simulate_glued_${impl} 0 "attachments: " simulate ${PROJECT_SOURCE_DIR}/fixtures/scenes/bunny-glued.json --frames 10 --out ${OUT}/glued-${impl} --impl ${impl})
endforeach()
softmarch_cli(simulate_glued_bullet 2 "--impl bullet cannot simulate this scene: the bullet peer has no attachments between bodies" simulate ${PROJECT_SOURCE_DIR}/fixtures/scenes/bunny-glued.json --frames 1 --out ${OUT}/x --impl bullet)
# The same bunnies under physics.solver direct, the attached one 1000 times denser (its ties are rows
# of the direct system): it runs and reports its gap.
softmarch_cli(simulate_glued_direct 0 "attachments: 41, the widest gap over the run" simulate ${ST}/glued_direct.json --frames 3 --out ${OUT}/glued-direct)
softmarch_cli(simulate_attach_outside 2 "/bodies/1/attach: vertex 7, at (" simulate ${ST}/attach_outside.json --frames 1 --out ${OUT}/x)
softmarch_cli(simulate_pin_keyframes_smooth 0 "349 particles (2 pinned, 2 of them moving)" simulate ${ST}/pin_keyframes_smooth.json --frames 15 --out ${OUT}/smooth --impl optimized)
softmarch_cli(simulate_pin_keyframes_backwards 2 "/bodies/0/pin/keyframes/1/time: keyframe times must increase: 0.5 s after 1 s at /bodies/0/pin/keyframes/0" simulate ${ST}/pin_keyframes_backwards.json --frames 1 --out ${OUT}/x)
softmarch_cli(simulate_pin_two_groups 2 "/bodies/0/pin/1: vertex 1 is in two pin groups (also in /bodies/0/pin/0)" simulate ${ST}/pin_two_groups.json --frames 1 --out ${OUT}/x)
softmarch_cli(simulate_no_frames 2 "--frames N is required" simulate ${PROJECT_SOURCE_DIR}/fixtures/scenes/bunny-drop.json --out ${OUT}/x)
softmarch_cli(simulate_no_out 2 "--out DIR is required" simulate ${PROJECT_SOURCE_DIR}/fixtures/scenes/bunny-drop.json --frames 1)
softmarch_cli(simulate_bad_impl 2 "unknown simulate backend 'fast'" simulate ${PROJECT_SOURCE_DIR}/fixtures/scenes/bunny-drop.json --frames 1 --out ${OUT}/x --impl fast)
softmarch_cli(simulate_no_bodies 2 "/bodies: the scene has no soft bodies" simulate ${ST}/no_bodies.json --frames 1 --out ${OUT}/x)
softmarch_cli(simulate_missing_mesh 2 "/bodies/0/mesh" simulate ${ST}/missing_mesh.json --frames 1 --out ${OUT}/x)
softmarch_cli(simulate_nan_mesh 2 "nan.node:4" simulate ${ST}/nan_mesh.json --frames 1 --out ${OUT}/x)
softmarch_cli(simulate_sliver 2 "sliver.node: /bodies/0/mesh: tet 0 (volume 1.67e-21 m^3) is flat within rounding" simulate ${ST}/sliver.json --frames 1 --out ${OUT}/x)
# Gravity of 1e300 m/s²: the particles stay finite, their kinetic and potential energies overflow.
softmarch_cli(simulate_energy_overflow 1 "the particles are finite but kinetic_energy, potential_energy overflow a double at frame 1" simulate ${ST}/huge_gravity.json --frames 3 --out ${OUT}/huge_gravity)
# An initial velocity of 1e300 m/s: the kinetic energy of frame 0 overflows; bad input, nothing written.
softmarch_cli(simulate_initial_energy_overflow 2 "/bodies/0/velocity: the body's initial kinetic energy overflows a double" simulate ${ST}/huge_velocity.json --frames 3 --out ${OUT}/huge_velocity)
softmarch_cli(simulate_bad_density 2 "/bodies/0/density" simulate ${ST}/bad_density.json --frames 1 --out ${OUT}/x)
softmarch_cli(simulate_direct 0 "wrote ${OUT}/direct/diagnostics.csv" simulate ${ST}/direct_solver.json --frames 3 --out ${OUT}/direct)
softmarch_cli(simulate_direct_optimized 2 "is built in the reference backend only" simulate ${ST}/direct_solver.json --frames 1 --out ${OUT}/x --impl optimized)
softmarch_cli(simulate_direct_body_contacts 0 "wrote ${OUT}/direct_bodies/diagnostics.csv" simulate ${ST}/direct_body_contacts.json --frames 1 --out ${OUT}/direct_bodies)
# Two bunnies started 5 cm apart, into each other: the summary names the deepest vertex inside
# (frame 0, the start: 6.7 cm from the other's surface).
softmarch_cli(simulate_body_overlap 0 "deepest body penetration 0.0673 m, at frame 0 (a vertex of /bodies/1 inside /bodies/0)"
              simulate ${ST}/body_overlap.json --frames 2 --out ${OUT}/overlap)
softmarch_cli(simulate_stiff_warning 0 "warning: /bodies/0: Neo-Hookean stiffness number" simulate ${ST}/stiff_neo_hookean.json --frames 1 --out ${OUT}/stiff)
# Two tets on the same side of their common face (tests/core XpbdWorld.OverlappingTetsAreRefusedOrCounted).
softmarch_cli(simulate_overlap_warning 0 "warning: /bodies/0/mesh: 1 pairs of tets lie on the same side of a face they share, so they overlap (the first: tets 0 and 1 at face (1, 2, 3))"
              simulate ${ST}/overlap.json --frames 1 --out ${OUT}/overlap_tets)
# 1000 substeps a frame: gravity's pull in a substep, g h^2 = 2.7e-9 m, is below the float rounding
# of the bunny's positions (3e-8 m at 0.5 m from its origin), which the optimized backend warns of
# (optimized/cpu/xpbd.h, float_caveats); the reference, in double, does not.
softmarch_cli(simulate_float_caveat 0 "warning: /bodies/0: the optimized backend's float positions (0.51 m from the body's origin) round by up to 3e-08 m"
              simulate ${ST}/fine_substeps.json --frames 1 --out ${OUT}/fine_opt --impl optimized)
softmarch_cli_without(simulate_float_caveat_reference 0 "wrote ${OUT}/fine_ref/diagnostics.csv" "float positions"
                      simulate ${ST}/fine_substeps.json --frames 1 --out ${OUT}/fine_ref)
# Found by fuzzing: at young_modulus 1e300 the advised substep count, cast to int, read
# "substeps >= -2147483648"; past the scene format's limit the warning now names the other remedies.
softmarch_cli_without(simulate_stiff_warning_extreme 0 "substeps (the scene format takes up to 100000), so use a smaller young_modulus"
                      "-2147483648" simulate ${ST}/stiff_neo_hookean_extreme.json --frames 1 --out ${OUT}/stiff_extreme)
# The same body under the direct solve, whose geometric stiffness holds it: no warning.
softmarch_cli_without(simulate_stiff_direct 0 "wrote ${OUT}/stiff_direct/diagnostics.csv" "Neo-Hookean stiffness number"
                      simulate ${ST}/stiff_neo_hookean_direct.json --frames 1 --out ${OUT}/stiff_direct)

# softmarch render and softmarch diff.
set(RT ${CMAKE_CURRENT_SOURCE_DIR}/apps/render)
softmarch_cli(render_help 0 "--depth OUT.pfm" render --help)
softmarch_cli(render_reference 0 "render reference: 32x18" render ${RT}/sphere.json -o ${OUT}/ref.png --depth ${OUT}/ref.pfm --impl reference --stats)
softmarch_cli(render_optimized 0 "steps per ray histogram" render ${RT}/sphere.json -o ${OUT}/opt.png --depth ${OUT}/opt.pfm --stats --threads 1)
softmarch_cli(render_embree 0 "render embree" render ${RT}/sphere.json -o ${OUT}/embree.png --depth ${OUT}/embree.pfm --impl embree)
softmarch_cli(render_osmesa 0 "render osmesa" render ${RT}/sphere.json -o ${OUT}/osmesa.png --impl osmesa)
softmarch_cli(render_spheres 0 "32x18" render --spheres 50 -o ${OUT}/spheres.png --shadow hard --width 32 --height 18)
softmarch_cli(render_bad_radius 2 "/sdf/children/1/radius" render ${RT}/bad_radius.json -o ${OUT}/x.png)
softmarch_cli(render_refused 2 "soft shadows" render ${RT}/soft.json -o ${OUT}/x.png --impl embree)
softmarch_cli(render_no_out 2 "-o OUT.png is required" render ${RT}/sphere.json)
softmarch_cli(render_bad_folder 2 "does not exist" render ${RT}/sphere.json -o /nonexistent/x.png)
softmarch_cli(render_bad_impl 2 "unknown render backend 'fast'" render ${RT}/sphere.json -o ${OUT}/x.png --impl fast)
softmarch_cli(render_scene_and_spheres 2 "one of them" render ${RT}/sphere.json --spheres 3 -o ${OUT}/x.png)
softmarch_cli(render_missing_scene 2 "nope.json" render ${RT}/nope.json -o ${OUT}/x.png)
set_tests_properties(cli.render_reference cli.render_optimized cli.render_embree PROPERTIES FIXTURES_SETUP render_images)
softmarch_cli(diff_same 0 "PASS" diff ${OUT}/ref.png ${OUT}/ref.png --out ${OUT}/heat.png)
softmarch_cli(diff_twins 0 "PASS" diff ${OUT}/ref.png ${OUT}/opt.png)
softmarch_cli(diff_depth 0 "hit/miss disagree 0" diff ${OUT}/ref.pfm ${OUT}/embree.pfm --interior --tol 2.02e-3)
softmarch_cli(diff_different 1 "FAIL" diff ${OUT}/ref.png ${OUT}/spheres.png --max-fraction 0)
softmarch_cli(diff_kinds 2 "two .png images or two .pfm" diff ${OUT}/ref.png ${OUT}/ref.pfm)
softmarch_cli(diff_missing 2 "nope.png" diff ${OUT}/ref.png ${OUT}/nope.png)
softmarch_cli(diff_sizes 2 "differs from" diff ${OUT}/ref.png ${PROJECT_SOURCE_DIR}/fixtures/golden/golden_sphere.png)
set_tests_properties(cli.diff_sizes PROPERTIES FIXTURES_REQUIRED render_images)
set_tests_properties(cli.diff_same cli.diff_twins cli.diff_depth cli.diff_kinds PROPERTIES FIXTURES_REQUIRED render_images)
set_tests_properties(cli.diff_different PROPERTIES FIXTURES_REQUIRED "render_images;spheres_image")
set_tests_properties(cli.render_spheres PROPERTIES FIXTURES_SETUP spheres_image)
