# `cmake --build build-cov --target coverage` runs the tests and writes an lcov HTML report to
# build-cov/coverage/index.html, with line coverage per folder (core/, reference/, ...).
if(SOFTMARCH_COVERAGE)
  find_program(LCOV lcov REQUIRED)
  find_program(GENHTML genhtml REQUIRED)
  add_custom_target(coverage
    COMMAND ${LCOV} --quiet --zerocounters --directory ${CMAKE_BINARY_DIR}
    COMMAND ${CMAKE_CTEST_COMMAND} --output-on-failure -j 2
    COMMAND ${LCOV} --quiet --capture --directory ${CMAKE_BINARY_DIR} --output-file coverage.all.info
    COMMAND ${LCOV} --quiet --extract coverage.all.info "${CMAKE_SOURCE_DIR}/*" --output-file coverage.src.info
    COMMAND ${LCOV} --quiet --remove coverage.src.info "${CMAKE_SOURCE_DIR}/tests/*" "${CMAKE_SOURCE_DIR}/bench/*" --output-file coverage.info
    COMMAND ${GENHTML} --quiet coverage.info --output-directory coverage
    COMMAND ${LCOV} --quiet --extract coverage.info "${CMAKE_SOURCE_DIR}/core/*" --output-file coverage.core.info
    COMMAND ${LCOV} --quiet --extract coverage.info "${CMAKE_SOURCE_DIR}/reference/*" --output-file coverage.reference.info
    COMMAND ${CMAKE_COMMAND} -E echo "--- core/ ---"
    COMMAND ${LCOV} --summary coverage.core.info
    COMMAND ${CMAKE_COMMAND} -E echo "--- reference/ ---"
    COMMAND ${LCOV} --summary coverage.reference.info
    COMMAND ${CMAKE_COMMAND} -E echo "HTML report: ${CMAKE_BINARY_DIR}/coverage/index.html"
    WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
    VERBATIM  # the shell must not expand the lcov patterns
    USES_TERMINAL)
endif()
