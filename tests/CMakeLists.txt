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
  SOURCES core/io_test.cpp core/scene_test.cpp core/mesh_test.cpp core/tessellate_test.cpp core/fixtures_test.cpp
  LIBS softmarch_core)
softmarch_test(test_reference
  SOURCES reference/sdf_test.cpp reference/sdf_properties_test.cpp reference/delaunay_test.cpp reference/tetra_test.cpp
  LIBS softmarch_reference softmarch_conformance)
softmarch_test(test_optimized
  SOURCES optimized/sdf_program_test.cpp optimized/delaunay_test.cpp
  LIBS softmarch_optimized softmarch_conformance TBB::tbb)
softmarch_test(test_oracles
  SOURCES oracles/oracles_test.cpp oracles/delaunay_oracle_test.cpp
  LIBS softmarch_conformance)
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
foreach(cmd render simulate diff bench report)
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
