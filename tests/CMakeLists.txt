find_package(GTest REQUIRED)
include(GoogleTest)

# One test file per source file, linked into one binary to keep link time low.
# It links the same libortholab as the executable (one registry per process)
# and every static layer.
file(GLOB ORTHOLAB_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
add_executable(ortholab_tests ${ORTHOLAB_TEST_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/main.cc
                              ${CMAKE_CURRENT_SOURCE_DIR}/mpc_shaped_qp.cc
                              ${CMAKE_CURRENT_SOURCE_DIR}/riccati_test_util.cc)
target_link_libraries(ortholab_tests PRIVATE ortholab_render ortholab_sweep
                                             ZLIB::ZLIB GTest::gtest)
# The source root for tests that read shipped files by absolute path: a
# test-only definition, the library and the executable have none.
target_compile_definitions(ortholab_tests PRIVATE
  ORTHOLAB_BINARY="$<TARGET_FILE:ortholab>"
  ORTHOLAB_TEST_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(ortholab_tests ortholab)
# Checked builds: test code at -O0 (it compiles in half the time; the code
# under test keeps the build's optimisation).
if(ORTHOLAB_SANITIZE)
  target_compile_options(ortholab_tests PRIVATE -O0)
endif()

# The tests that run variants on several threads, alone, for the
# ThreadSanitizer build (scripts/test-sanitizers); not built by default.
add_executable(ortholab_thread_tests EXCLUDE_FROM_ALL
  ${CMAKE_CURRENT_SOURCE_DIR}/sweep_runner_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/tune_test.cc ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
target_link_libraries(ortholab_thread_tests PRIVATE ortholab_sweep GTest::gtest)
target_compile_definitions(ortholab_thread_tests PRIVATE
  ORTHOLAB_BINARY="$<TARGET_FILE:ortholab>"
  ORTHOLAB_TEST_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
if(ORTHOLAB_SANITIZE)
  target_compile_options(ortholab_thread_tests PRIVATE -O0)
endif()
# DataDir() of the test binary finds the source root through this marker.
ortholab_write_build_tree_marker(${CMAKE_CURRENT_BINARY_DIR})
# Test controller plugins (tests/plugins): libraries the registry tests load.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/plugins/CMakeLists.txt)
  add_subdirectory(plugins)
endif()
gtest_discover_tests(ortholab_tests
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
  DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 300)

# The Slurm end-to-end test (scripts/test-slurm): a real one-node cluster on
# localhost. Exit 77 when the daemons cannot start: a ctest skip, never a pass.
add_test(NAME slurm_local_cluster COMMAND ${CMAKE_SOURCE_DIR}/scripts/test-slurm)
set_tests_properties(slurm_local_cluster PROPERTIES
  SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE
  ENVIRONMENT "ORTHOLAB_BUILD_DIR=${CMAKE_BINARY_DIR}")

# Plotting (analysis/ortholab_plot.py) on hand-made fixtures; Debian's Python.
add_test(NAME analysis_plots COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/analysis/test_ortholab_plot.py)
set_tests_properties(analysis_plots PROPERTIES TIMEOUT 120)

# Layering: no file under src/X includes a folder (or a third-party header)
# that X may not depend on; public headers include only public ones.
add_test(NAME layering
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_layering.py
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(layering PROPERTIES TIMEOUT 60)

# Install, move the prefix, run from outside the source tree and compare
# with the build tree (scripts/test-install). RUN_SERIAL: it runs every
# shipped experiment twice on both cores.
add_test(NAME install_relocated COMMAND ${CMAKE_SOURCE_DIR}/scripts/test-install)
set_tests_properties(install_relocated PROPERTIES
  TIMEOUT 900 RUN_SERIAL TRUE
  ENVIRONMENT "ORTHOLAB_BUILD_DIR=${CMAKE_BINARY_DIR}")

# Fuzz targets and their regression inputs (tests/fuzz).
add_subdirectory(fuzz)

# The report in headless Chromium (tests/report_browser_test.py): no broken
# image, no script error, table-of-contents links resolve, sorting works.
# Exit 77 when Chromium cannot start: a skip, never a pass.
add_test(NAME report_browser
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/report_browser_test.py
                 ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(report_browser PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 180)
