find_package(GTest REQUIRED)
include(GoogleTest)

# One test file per source file, linked into one test binary per area (the
# layer under test), so a newcomer runs the area they touch
# (build/tests/ortholab_controllers_tests) and a test binary that replaces
# malloc (alloc) does so for its own tests only. Every binary links the same
# static layers as the executable (ortholab_core_static: internal symbols
# stay reachable); the test plugins link the shared libortholab.
# Every *_test.cc must belong to exactly one area: a new file is added here.
set(ORTHOLAB_TEST_AREAS core qp metrics model controllers experiment report
                        sweep app papers alloc)
set(ORTHOLAB_TESTS_core config files input json_path json_reader paths process text
                        plant)
set(ORTHOLAB_TESTS_qp alglib_qp dense_kernels kernel_isa mpc_shaped_qp ocp_qp
                      qp_solver riccati_factor
                      riccati_ipm riccati_ipm_core riccati_polish
                      riccati_structure sparse_matrix)

set(ORTHOLAB_TESTS_metrics metrics stats trace_csv trace_scorer)
set(ORTHOLAB_TESTS_model ik linearize linearize_stirling linearize_timing)
set(ORTHOLAB_TESTS_controllers admittance controller_contract impedance
                               impedance_filter joint_tracker mpc pid3 plugin_handshake
                               registry)
set(ORTHOLAB_TESTS_experiment compose compute_timer environment fixator_model hand
                              hand_estimate inspect
                              observation runner runner_integrator runner_stages
                              signal spec spline joint_reference uncertainty
                              xmate_model)
set(ORTHOLAB_TESTS_report check identity pivot report_identify report_page report_robust result
                          results_dir results_store shipped_metrics store_query
                          summary_folder table)
set(ORTHOLAB_TESTS_sweep fit pareto slurm sweep_merge sweep_plan_io sweep_runner sweep_spec
                        sweep_summary tune
                        worker_pool)
set(ORTHOLAB_TESTS_app cli cli_sweep cli_tune controllers_command fit_command
                       query_command
                       hostile_input
                       inspect_command
                       linearize_command render)
set(ORTHOLAB_TESTS_papers paper_a paper_a_sim paper_b_robustness paper_table
                          shipped_claims
                          verdict)
set(ORTHOLAB_TESTS_alloc alloc)

file(GLOB ORTHOLAB_TEST_FILES CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
     ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
set(ORTHOLAB_TEST_ASSIGNED)
foreach(area ${ORTHOLAB_TEST_AREAS})
  foreach(t ${ORTHOLAB_TESTS_${area}})
    if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${t}_test.cc)
      message(FATAL_ERROR "tests/CMakeLists.txt: area ${area} names ${t}_test.cc, which does not exist")
    endif()
    list(APPEND ORTHOLAB_TEST_ASSIGNED ${t}_test.cc)
  endforeach()
endforeach()
set(unique ${ORTHOLAB_TEST_ASSIGNED})
list(REMOVE_DUPLICATES unique)
list(LENGTH unique n_unique)
list(LENGTH ORTHOLAB_TEST_ASSIGNED n_assigned)
if(NOT n_unique EQUAL n_assigned)
  message(FATAL_ERROR "tests/CMakeLists.txt: a test file is in two areas")
endif()
foreach(f ${ORTHOLAB_TEST_FILES})
  list(FIND ORTHOLAB_TEST_ASSIGNED ${f} at)
  if(at EQUAL -1)
    message(FATAL_ERROR "tests/CMakeLists.txt: ${f} belongs to no test area (ORTHOLAB_TESTS_<area>)")
  endif()
endforeach()

# QP test problems and checks shared by the qp and alloc binaries, built
# once.
add_library(ortholab_test_qp_problems STATIC
            ${CMAKE_CURRENT_SOURCE_DIR}/mpc_shaped_qp.cc
            ${CMAKE_CURRENT_SOURCE_DIR}/qp_test_problems.cc
            ${CMAKE_CURRENT_SOURCE_DIR}/riccati_test_util.cc)
target_link_libraries(ortholab_test_qp_problems PUBLIC ortholab_core_internal
                                                       GTest::gtest)
if(ORTHOLAB_SANITIZE)
  target_compile_options(ortholab_test_qp_problems PRIVATE -O0)
  if(ORTHOLAB_SANITIZE MATCHES "undefined")
    target_compile_options(ortholab_test_qp_problems PRIVATE -fno-sanitize=undefined)
  endif()
endif()

set(ORTHOLAB_TEST_BINARIES)
set(ORTHOLAB_TEST_PCH "")
foreach(area ${ORTHOLAB_TEST_AREAS})
  if(NOT ORTHOLAB_TESTS_${area})
    continue()
  endif()
  set(target ortholab_${area}_tests)
  set(sources ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
  foreach(t ${ORTHOLAB_TESTS_${area}})
    list(APPEND sources ${CMAKE_CURRENT_SOURCE_DIR}/${t}_test.cc)
  endforeach()
  add_executable(${target} ${sources})
  target_link_libraries(${target} PRIVATE ortholab_render ortholab_sweep
                                          ortholab_papers ZLIB::ZLIB
                                          GTest::gtest)
  if(area STREQUAL "qp" OR area STREQUAL "alloc")
    target_link_libraries(${target} PRIVATE ortholab_test_qp_problems)
  endif()
  # The source root for tests that read shipped files by absolute path: a
  # test-only definition, the library and the executable have none.
  target_compile_definitions(${target} PRIVATE
    ORTHOLAB_BINARY="$<TARGET_FILE:ortholab>"
    ORTHOLAB_TEST_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(${target} ortholab)
  # Four test files to a unit (a name at namespace scope must be unique in
  # its binary), their common headers precompiled once per tree and shared
  # by every test binary (CMakeLists.txt, ORTHOLAB_UNITY_TESTS).
  if(ORTHOLAB_UNITY_TESTS)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON
                                               UNITY_BUILD_BATCH_SIZE 4)
  endif()
  if(NOT ORTHOLAB_PCH)
  elseif(NOT ORTHOLAB_TEST_PCH)
    target_precompile_headers(${target} PRIVATE <gtest/gtest.h>
                              <nlohmann/json.hpp> <string> <vector> <map>)
    set(ORTHOLAB_TEST_PCH ${target})
  else()
    target_precompile_headers(${target} REUSE_FROM ${ORTHOLAB_TEST_PCH})
  endif()
  # Test code at -O0 in checked builds and -O1 in optimised ones: it
  # compiles in half and two thirds of the time (tune_test.cc: 8.8 s at -O1
  # against 13.3 s at -O3); the code under test keeps the build's
  # optimisation.
  # Checked builds instrument the test code for ASan alone: UBSan's checks
  # stay on every library object (the code under test), and leaving them out
  # of the tests' own code compiles it in 30 % less time (tune_test.cc:
  # 5.4 s against 7.8 s).
  if(ORTHOLAB_SANITIZE)
    target_compile_options(${target} PRIVATE -O0)
    if(ORTHOLAB_SANITIZE MATCHES "undefined")
      target_compile_options(${target} PRIVATE -fno-sanitize=undefined)
    endif()
  elseif(CMAKE_BUILD_TYPE MATCHES "^(Release|RelWithDebInfo)$")
    target_compile_options(${target} PRIVATE -O1)
  endif()
  gtest_discover_tests(${target}
    WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
    DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT 300)
  list(APPEND ORTHOLAB_TEST_BINARIES ${target})
endforeach()
# The names of the test binaries, for scripts/test-sanitizers.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/test_binaries.txt "")
foreach(target ${ORTHOLAB_TEST_BINARIES})
  file(APPEND ${CMAKE_CURRENT_BINARY_DIR}/test_binaries.txt "${target}\n")
endforeach()

# The tests of what runs on several threads (the trace hash thread of
# core/files.cc, exercised by the files tests and by every run with a trace),
# for the ThreadSanitizer build (scripts/test-sanitizers); not built by
# default. The sweep and tune tests stay here: their variants run in forked
# worker processes (sweep/worker_pool.h), forked while the test process runs
# one thread, so TSan checks each worker's trace hash thread too.
add_executable(ortholab_thread_tests EXCLUDE_FROM_ALL
  ${CMAKE_CURRENT_SOURCE_DIR}/sweep_runner_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/sweep_summary_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/tune_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/files_test.cc ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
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

# The Slurm end-to-end test (scripts/test-slurm): a real one-node cluster on
# localhost. Exit 77 when the daemons cannot start: a ctest skip, never a pass.
add_test(NAME slurm_local_cluster COMMAND ${CMAKE_SOURCE_DIR}/scripts/test-slurm)
set_tests_properties(slurm_local_cluster PROPERTIES
  SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE
  ENVIRONMENT "ORTHOLAB_BUILD_DIR=${CMAKE_BINARY_DIR}")

# Plotting (analysis/ortholab_plot.py) on hand-made fixtures; Debian's Python.
add_test(NAME analysis_plots COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/analysis/test_ortholab_plot.py)
set_tests_properties(analysis_plots PROPERTIES TIMEOUT 120)

# A Python check (Debian's Python) as ctest NAME: tests/SCRIPT ARGS...
function(ortholab_python_check name script)
  add_test(NAME ${name} COMMAND /usr/bin/python3
                                ${CMAKE_CURRENT_SOURCE_DIR}/${script} ${ARGN})
  set_tests_properties(${name} PROPERTIES TIMEOUT 120)
endfunction()

# Layering: no file under src/X includes a folder (or a third-party header)
# that X may not depend on, public headers counted as the layer that
# implements them; public headers include only public ones.
ortholab_python_check(layering check_layering.py ${CMAKE_SOURCE_DIR})
# Comments of src/ and include/ cite only files that exist.
ortholab_python_check(comment_paths check_comment_paths.py ${CMAKE_SOURCE_DIR})
# Papers are cited by title, never by a file path: shipped docs, the paper
# tables and verdicts, and what `ortholab table` prints of them.
ortholab_python_check(paper_citations check_paper_citations.py
                      ${CMAKE_SOURCE_DIR} --ortholab $<TARGET_FILE:ortholab>)
# The two checks above on made-up trees: each reports its violation.
ortholab_python_check(check_scripts check_scripts_test.py
                      ${CMAKE_CURRENT_SOURCE_DIR})
# ALGLIB is a reference backend loaded on demand: libortholab.so and the
# executable have no NEEDED libalglib, the module libortholab_alglib.so has.
ortholab_python_check(no_alglib_in_shipped check_needed.py libalglib
                      --absent $<TARGET_FILE:ortholab_core>
                      $<TARGET_FILE:ortholab>
                      --present $<TARGET_FILE:ortholab_alglib>)
# SQLite is linked into the executable (a `run` does not load and bind it).
if(ORTHOLAB_SQLITE3_STATIC)
  ortholab_python_check(no_sqlite_needed check_needed.py libsqlite3
                        --absent $<TARGET_FILE:ortholab>)
endif()
if(TARGET ortholab_python)
  # libpython is in libortholab_python.so alone, loaded for a .py plugin.
  ortholab_python_check(no_libpython_in_shipped check_needed.py libpython
                        --absent $<TARGET_FILE:ortholab_core>
                        $<TARGET_FILE:ortholab>
                        --present $<TARGET_FILE:ortholab_python>)
  # Python controllers through the executable (python/tests).
  add_test(NAME python_controllers
           COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider
                   ${CMAKE_SOURCE_DIR}/python/tests/test_controllers.py)
  set_tests_properties(python_controllers PROPERTIES TIMEOUT 120
    ENVIRONMENT "ORTHOLAB_BUILD_DIR=${CMAKE_BINARY_DIR}")
endif()

# The plugin boundary: libortholab.so exports fewer than 150 ortholab::
# symbols (the public API of include/ortholab/, nothing internal).
add_test(NAME exported_symbols
         COMMAND ${CMAKE_COMMAND} -DLIB=$<TARGET_FILE:ortholab_core> -DLIMIT=150
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_exports.cmake)
set_tests_properties(exported_symbols PROPERTIES TIMEOUT 60)

# Install, move the prefix, run from outside the source tree and compare
# with the build tree (scripts/test-install; scripts/test hands it the
# build tree's results of its own phase, ORTHOLAB_REFERENCE_RESULTS, so it
# runs the shipped experiments once, installed, beside the other tests).
add_test(NAME install_relocated COMMAND ${CMAKE_SOURCE_DIR}/scripts/test-install)
set_tests_properties(install_relocated PROPERTIES
  TIMEOUT 900
  ENVIRONMENT "ORTHOLAB_BUILD_DIR=${CMAKE_BINARY_DIR}")

# The Python package (python/tests, docs/python.md) against the CLI: pytest
# with Debian's Python, the package from the build tree.
if(TARGET ortholab_python)
  add_test(NAME python_package
           COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider
                   ${CMAKE_SOURCE_DIR}/python/tests
           WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  set_tests_properties(python_package PROPERTIES TIMEOUT 180
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;ORTHOLAB_BIN=$<TARGET_FILE:ortholab>")
endif()

# Fuzz targets and their regression inputs (tests/fuzz).
add_subdirectory(fuzz)

# The report in headless Chromium (tests/report_browser_test.py): no broken
# image, no script error, table-of-contents links resolve, sorting works.
# Exit 77 when Chromium cannot start: a skip, never a pass.
add_test(NAME report_browser
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/report_browser_test.py
                 ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(report_browser PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 180)

# Every shipped file (experiments/**: specs, sweeps, thresholds, claims) and
# the result.json / summary.json of a real run and sweep validate against
# the JSON Schemas the build wrote (python3-jsonschema); wrong files fail.
add_test(NAME schemas COMMAND /usr/bin/python3
         ${CMAKE_CURRENT_SOURCE_DIR}/check_schemas.py ${CMAKE_SOURCE_DIR}
         $<TARGET_FILE:ortholab> ${CMAKE_BINARY_DIR}/share/ortholab/schemas)
set_tests_properties(schemas PROPERTIES TIMEOUT 300)

# The longest tests first (their seconds on a 2-core CI machine), so that
# `ctest -j` does not end on one of them while the other core idles. A
# build folder's own Testing/Temporary/CTestCostData.txt takes over after
# its first run.
foreach(cost install_relocated=45 paper_citations=24 report_browser=22 python_package=15
             slurm_local_cluster=14 python_controllers=9 analysis_plots=7)
  string(REPLACE "=" ";" cost ${cost})
  list(GET cost 0 name)
  list(GET cost 1 seconds)
  if(TEST ${name})
    set_tests_properties(${name} PROPERTIES COST ${seconds})
  endif()
endforeach()
