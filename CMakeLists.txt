# 3.24: $<LINK_LIBRARY:WHOLE_ARCHIVE,...> for the link probes.
cmake_minimum_required(VERSION 3.24)
project(ortholab VERSION 0.2.0 LANGUAGES CXX)
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(ORTHOLAB_BUILD_TESTS "Build the gtest suite" ON)
option(ORTHOLAB_BUILD_BENCH "Build the Google Benchmark binaries" ON)

# Checked builds (scripts/test-sanitizers): ORTHOLAB_SANITIZE is a
# -fsanitize= list ("address,undefined" or "thread"); every finding is fatal.
# ORTHOLAB_FUZZ (clang) adds libFuzzer coverage to all code and builds the
# fuzz_<name> binaries of tests/fuzz.
set(ORTHOLAB_SANITIZE "" CACHE STRING "-fsanitize= list for a checked build")
option(ORTHOLAB_FUZZ "Build the libFuzzer targets (clang)" OFF)
# CI builds three trees on two cores. Precompiled common headers
# (nlohmann/json; gtest for the tests) and test files compiled four to a
# unit cut the CPU of the experiment layer by 11 % and of the sweep tests
# by half (59.0 s -> 29.8 s, docs/PERFORMANCE.md "Build time").
option(ORTHOLAB_PCH "Precompile the common headers" ON)
option(ORTHOLAB_UNITY_TESTS "Compile the test files four to a unit" ON)
if(ORTHOLAB_SANITIZE)
  add_compile_options(-fsanitize=${ORTHOLAB_SANITIZE} -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${ORTHOLAB_SANITIZE})
  # The executable then exits normally, so the leak check runs (main.cc).
  add_compile_definitions(ORTHOLAB_SANITIZED)
endif()
if(ORTHOLAB_FUZZ AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "ORTHOLAB_FUZZ needs clang (CXX=clang++)")
endif()

include(GNUInstallDirs)
include(cmake/check_version.cmake)
ortholab_check_version(${CMAKE_SOURCE_DIR}/include/ortholab/version.h)

find_package(mujoco REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(NLopt REQUIRED)
# tinyxml2 (libtinyxml2-dev, the XML parser MuJoCo itself uses): reading an
# MJCF's includes and asset files for a run's identity (src/report/identity.cc).
find_package(tinyxml2 REQUIRED)
find_package(PkgConfig REQUIRED)
# OSMesa: its headers only; libOSMesa is loaded with dlopen when rendering.
pkg_check_modules(OSMESA REQUIRED osmesa)
# zlib (zlib1g-dev): PNG frames (src/render) and the results store's
# compressed rows (src/report/results_store.cc; Python's zlib reads them).
find_package(ZLIB REQUIRED)
# SQLite (libsqlite3-dev): a sweep's results store (src/report/results_store.cc)
# and `query` (src/report/store_query.cc).
find_package(SQLite3 REQUIRED)
# Executables link it statically when libsqlite3-dev ships the archive:
# only sweeps use it, and as a shared library every process (a 200 ms `run`
# too) paid its 1596 symbol bindings at start (BIND_NOW) and its mapping's
# page faults (docs/PERFORMANCE.md, "Issue 33, third session"). Shared
# objects (the Python package's module) link the shared library: Debian's
# archive is not position independent.
find_library(ORTHOLAB_SQLITE3_STATIC NAMES libsqlite3.a)
add_library(ortholab_sqlite3 INTERFACE)
if(ORTHOLAB_SQLITE3_STATIC)
  set(ORTHOLAB_IN_EXE "$<STREQUAL:$<TARGET_PROPERTY:TYPE>,EXECUTABLE>")
  target_include_directories(ortholab_sqlite3 INTERFACE ${SQLite3_INCLUDE_DIRS})
  target_link_libraries(ortholab_sqlite3 INTERFACE
    "$<${ORTHOLAB_IN_EXE}:${ORTHOLAB_SQLITE3_STATIC}>"
    "$<${ORTHOLAB_IN_EXE}:m>"
    "$<$<NOT:${ORTHOLAB_IN_EXE}>:SQLite::SQLite3>")
else()
  target_link_libraries(ortholab_sqlite3 INTERFACE SQLite::SQLite3)
endif()
# ALGLIB (libalglib-dev, reference QP backend, only in the module
# libortholab_alglib.so): found by hand, its headers sit in libalglib/ and
# are included without that prefix.
find_library(ALGLIB_LIBRARY NAMES alglib)
find_path(ALGLIB_INCLUDE_DIR NAMES optimization.h PATH_SUFFIXES libalglib)
if(NOT ALGLIB_LIBRARY OR NOT ALGLIB_INCLUDE_DIR)
  message(FATAL_ERROR "ALGLIB not found: apt-get install libalglib-dev")
endif()
# Debian ships two configs (nlopt and nlopt_cxx) that export different names.
if(TARGET NLopt::nlopt_cxx)
  set(ORTHOLAB_NLOPT_TARGET NLopt::nlopt_cxx)
else()
  set(ORTHOLAB_NLOPT_TARGET NLopt::nlopt)
endif()

# The git commit goes into every result.json; it is read at configure time
# and refreshed by a custom target so rebuilding after a commit picks it up.
# Only src/report and src/app include it, so a commit relinks no library.
set(ORTHOLAB_GEN_DIR ${CMAKE_BINARY_DIR}/generated)
add_custom_target(ortholab_version_header
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR}
          -DOUT=${ORTHOLAB_GEN_DIR}/ortholab_version.h
          -DVERSION=${PROJECT_VERSION}
          -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${ORTHOLAB_GEN_DIR}/ortholab_version.h)

# Build-tree marker: DataDir() (src/core/paths.h) reads the source root from
# this file next to a build-tree binary, so no source path is compiled in.
function(ortholab_write_build_tree_marker dir)
  file(WRITE ${dir}/ortholab-build-tree "${CMAKE_SOURCE_DIR}\n")
endfunction()
ortholab_write_build_tree_marker(${CMAKE_BINARY_DIR})

# Warnings, and __FILE__ (ORTHOLAB_CHECK messages) relative to the source
# root so the binaries hold no source path.
# In a fuzz build, the coverage the fuzzer steers by (ortholab's own code).
function(ortholab_compile_options target)
  target_compile_options(${target} PRIVATE -Wall -Wextra
    -fmacro-prefix-map=${CMAKE_SOURCE_DIR}/=)
  if(ORTHOLAB_FUZZ)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link)
  endif()
endfunction()

# nlohmann/json parsed once per layer, not once per source file.
function(ortholab_precompile target)
  if(ORTHOLAB_PCH)
    target_precompile_headers(${target} PRIVATE <nlohmann/json.hpp> <string>
                              <vector> <map>)
  endif()
endfunction()

# One target per source folder; the allowed include graph is checked by
# tests/check_layering.py and the link graph by the probes below.
#
# Include roots: src/ for internal headers ("core/x.h"), include/ for the
# public ones (<ortholab/x.h>).
add_library(ortholab_src INTERFACE)
target_include_directories(ortholab_src INTERFACE ${CMAKE_SOURCE_DIR}/src
                                                  ${CMAKE_SOURCE_DIR}/include)

# --- Layers of the shared library libortholab (ortholab::core) -------------
# OBJECT libraries, position independent, combined into ortholab_core.
function(ortholab_object_layer target)
  file(GLOB sources CONFIGURE_DEPENDS ${ARGN})
  add_library(${target} OBJECT ${sources})
  # Hidden by default: libortholab.so exports only what the public headers
  # mark ORTHOLAB_API (include/ortholab/export.h).
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  # Position independent without the cost of interposable calls: the
  # library's functions may be inlined into each other as in a static build.
  target_compile_options(${target} PRIVATE -fno-semantic-interposition)
  target_link_libraries(${target} PUBLIC ortholab_src)
  ortholab_compile_options(${target})
  ortholab_precompile(${target})
endfunction()

# src/core: errors, JSON reading, paths, files.
ortholab_object_layer(ortholab_base src/core/*.cc)
target_link_libraries(ortholab_base PUBLIC nlohmann_json::nlohmann_json)

# src/plant: one run's MuJoCo model/data pair.
ortholab_object_layer(ortholab_plant src/plant/*.cc)
target_link_libraries(ortholab_plant PUBLIC ortholab_base mujoco::mujoco)

# src/qp without the ALGLIB backend: Eigen and core only.
ortholab_object_layer(ortholab_qp src/qp/ocp_qp.cc src/qp/ipm_*.cc
                                  src/qp/riccati*.cc src/qp/sparse_matrix.cc
                                  src/qp/kernel_isa.cc src/qp/dense_kernels.cc)
target_link_libraries(ortholab_qp PUBLIC ortholab_base Eigen3::Eigen)

# The ALGLIB reference solver's front (it flattens the OcpQp and loads the
# ALGLIB module with dlopen) and the factory that picks a backend by name.
ortholab_object_layer(ortholab_qp_alglib src/qp/alglib_qp.cc
                                         src/qp/qp_solver.cc)
target_link_libraries(ortholab_qp_alglib PUBLIC ortholab_qp
                                         PRIVATE ${CMAKE_DL_LIBS})
# Where an installed executable finds the module: P/bin/../LIBDIR.
target_compile_definitions(ortholab_qp_alglib PRIVATE
  ORTHOLAB_INSTALL_LIBDIR="${CMAKE_INSTALL_LIBDIR}")

# libortholab_alglib.so: ALGLIB behind the C interface of
# src/qp/alglib_backend.h, the only binary that links ALGLIB. Loaded on
# demand (AlglibModulePaths, qp/alglib_qp.h), so the shipped library
# and the executable do not link it (ctest no_alglib_in_shipped).
add_library(ortholab_alglib MODULE src/qp/alglib_backend.cc)
target_include_directories(ortholab_alglib PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_include_directories(ortholab_alglib SYSTEM PRIVATE
                           ${ALGLIB_INCLUDE_DIR})
target_link_libraries(ortholab_alglib PRIVATE ${ALGLIB_LIBRARY})
set_target_properties(ortholab_alglib PROPERTIES CXX_VISIBILITY_PRESET hidden)
ortholab_compile_options(ortholab_alglib)

# src/model: utilities over a MuJoCo model that controllers share (joint
# binding, differential IK, Stirling linearisation).
ortholab_object_layer(ortholab_model src/model/*.cc)
target_link_libraries(ortholab_model PUBLIC ortholab_plant Eigen3::Eigen)

# src/controllers: interface, registry with plugin loading (dlopen),
# built-in controllers.
ortholab_object_layer(ortholab_controllers src/controllers/*.cc)
target_link_libraries(ortholab_controllers
  PUBLIC ortholab_model ortholab_qp ortholab_qp_alglib Eigen3::Eigen
  PRIVATE ${CMAKE_DL_LIBS} Threads::Threads)

# libortholab.so: what controller plugins and the installed SDK link. It
# exports the public API only (tests/check_exports.cmake counts it). Its
# interface is the public headers: MuJoCo and nlohmann_json PUBLIC, the
# rest PRIVATE.
add_library(ortholab_core SHARED)
add_library(ortholab::core ALIAS ortholab_core)
target_link_libraries(ortholab_core
  PRIVATE ortholab_base ortholab_plant ortholab_qp ortholab_qp_alglib
          ortholab_model ortholab_controllers
  PUBLIC mujoco::mujoco nlohmann_json::nlohmann_json Threads::Threads)
target_include_directories(ortholab_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Pre-1.0: a minor release may break the ABI, so the soname carries it.
set_target_properties(ortholab_core PROPERTIES
  OUTPUT_NAME ortholab EXPORT_NAME core
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
# Every symbol the objects use must come from a declared dependency.
# (Not in a sanitized build: the sanitizer runtime lives in the executable.)
if(NOT ORTHOLAB_SANITIZE AND NOT ORTHOLAB_FUZZ)
  target_link_options(ortholab_core PRIVATE -Wl,--no-undefined)
endif()
# Whatever builds libortholab builds the module it loads.
add_dependencies(ortholab_core ortholab_alglib)
if(NOT ORTHOLAB_SANITIZE AND NOT ORTHOLAB_FUZZ)
  target_link_options(ortholab_alglib PRIVATE -Wl,--no-undefined)
endif()
# libortholab_python.so: Python controllers (src/pyplugin), the only binary
# that links libpython (pybind11 embed). The plugin loader dlopens it for a
# ".py" plugin (controllers/python_module.h), so neither libortholab nor the
# executable links Python (ctest no_libpython_in_shipped). Built when
# Debian's python3-dev and pybind11-dev are installed, unless
# ORTHOLAB_BUILD_PYTHON is OFF (the sanitizer trees; cmake/python.cmake).
set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Debian's Python")
find_package(Python3 COMPONENTS Interpreter Development)
find_package(pybind11 CONFIG)
if(Python3_FOUND AND pybind11_FOUND AND
   (NOT DEFINED ORTHOLAB_BUILD_PYTHON OR ORTHOLAB_BUILD_PYTHON))
  execute_process(COMMAND ${Python3_EXECUTABLE} -c
    "import sysconfig; print(sysconfig.get_config_var('INSTSONAME'))"
    OUTPUT_VARIABLE ORTHOLAB_PYTHON_SONAME OUTPUT_STRIP_TRAILING_WHITESPACE)
  add_library(ortholab_python MODULE src/pyplugin/python_controller.cc)
  target_include_directories(ortholab_python PRIVATE ${CMAKE_SOURCE_DIR}/src)
  target_link_libraries(ortholab_python PRIVATE ortholab_core pybind11::embed
                                                ${CMAKE_DL_LIBS})
  target_compile_definitions(ortholab_python PRIVATE
    ORTHOLAB_PYTHON_SONAME="${ORTHOLAB_PYTHON_SONAME}")
  # PREFIX "lib": pybind11's targets would name it like an extension.
  # Installed beside libortholab.so, which it links: RUNPATH $ORIGIN.
  set_target_properties(ortholab_python PROPERTIES PREFIX "lib"
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
    INSTALL_RPATH "$ORIGIN")
  ortholab_compile_options(ortholab_python)
else()
  message(STATUS "Python controllers off: no python3-dev/pybind11-dev")
endif()

# Calls inside libortholab bind to its own functions (no PLT indirection on
# the run loop's hot calls); a plugin cannot interpose them anyway.
target_link_options(ortholab_core PRIVATE -Wl,-Bsymbolic-functions)

# The same objects as a static archive: what the executable and the tests
# link, since they call internal (hidden) functions. A plugin they load
# brings libortholab.so, whose exported functions keep no state (the
# registry a plugin registers with is the loader's, through
# ControllerRegistrar).
add_library(ortholab_core_static STATIC)
target_link_libraries(ortholab_core_static
  PUBLIC ortholab_base ortholab_plant ortholab_qp ortholab_qp_alglib
         ortholab_model ortholab_controllers)

# What in-tree code above the shared library uses: its internal headers
# (src/, Eigen in controllers/*.h) besides the public interface. Never
# installed: plugins see only ortholab::core.
add_library(ortholab_core_internal INTERFACE)
target_link_libraries(ortholab_core_internal INTERFACE ortholab_core_static
                                                       ortholab_src
                                                       Eigen3::Eigen)

# --- Static layers linked into the executable and the tests --------------
function(ortholab_static_layer target)
  file(GLOB sources CONFIGURE_DEPENDS ${ARGN})
  add_library(${target} STATIC ${sources})
  target_link_libraries(${target} PUBLIC ortholab_src)
  ortholab_compile_options(${target})
  ortholab_precompile(${target})
endfunction()

# src/metrics: pure functions over traces; of ortholab only core's text
# helpers (messages, numbers) below it.
ortholab_static_layer(ortholab_metrics src/metrics/*.cc)
target_link_libraries(ortholab_metrics PUBLIC ortholab_core_static
                                              nlohmann_json::nlohmann_json)

# src/experiment: spec, signals, environment, the run loop.
ortholab_static_layer(ortholab_experiment src/experiment/*.cc)
target_link_libraries(ortholab_experiment PUBLIC ortholab_core_internal
                                                 ortholab_metrics)

# src/report: result files, tables, checks, the report page.
ortholab_static_layer(ortholab_report src/report/*.cc)
target_link_libraries(ortholab_report PUBLIC ortholab_experiment
                                      PRIVATE tinyxml2::tinyxml2
                                              ortholab_sqlite3 ZLIB::ZLIB)
target_include_directories(ortholab_report PRIVATE ${ORTHOLAB_GEN_DIR})
# The build type and sanitizers are part of a run's identity (identity.cc).
set(ORTHOLAB_BUILD_KIND "${CMAKE_BUILD_TYPE}")
if(ORTHOLAB_SANITIZE)
  string(APPEND ORTHOLAB_BUILD_KIND "+sanitize=${ORTHOLAB_SANITIZE}")
endif()
set_source_files_properties(src/report/identity.cc PROPERTIES
  COMPILE_DEFINITIONS "ORTHOLAB_BUILD_TYPE=\"${ORTHOLAB_BUILD_KIND}\"")
add_dependencies(ortholab_report ortholab_version_header)

# src/papers: the papers' own tables (paper_tables.json) and reproduction
# verdicts (claims.json), over the generic report layer.
ortholab_static_layer(ortholab_papers src/papers/*.cc)
target_link_libraries(ortholab_papers PUBLIC ortholab_report)

# src/sweep: sweeps, Slurm, tune (the only user of NLopt).
ortholab_static_layer(ortholab_sweep src/sweep/*.cc)
target_link_libraries(ortholab_sweep
  PUBLIC ortholab_report
  PRIVATE ${ORTHOLAB_NLOPT_TARGET} Threads::Threads)

# src/render: headless rendering, the only user of OSMesa and EGL (both
# dlopen'ed, headers only: a run that does not render never maps them, nor
# the LLVM OSMesa pulls in) and zlib (PNG frames).
ortholab_static_layer(ortholab_render src/render/*.cc)
target_include_directories(ortholab_render SYSTEM PRIVATE
                           ${OSMESA_INCLUDE_DIRS})
target_link_libraries(ortholab_render
  PUBLIC ortholab_experiment
  PRIVATE ZLIB::ZLIB ${CMAKE_DL_LIBS})

# The command line, the only user of CLI11.
file(GLOB ORTHOLAB_APP_SOURCES CONFIGURE_DEPENDS src/app/*.cc)
add_executable(ortholab ${ORTHOLAB_APP_SOURCES})
target_link_libraries(ortholab PRIVATE ortholab_render ortholab_sweep
                                       ortholab_papers CLI11::CLI11)
target_include_directories(ortholab PRIVATE ${ORTHOLAB_GEN_DIR})
add_dependencies(ortholab ortholab_version_header)
# A build of the executable builds the Python module it may load.
if(TARGET ortholab_python)
  add_dependencies(ortholab ortholab_python)
endif()
ortholab_compile_options(ortholab)
# Installed, the binary finds libortholab beside it in ../lib (relative, so
# the prefix can move); the build tree keeps CMake's build RPATH.
file(RELATIVE_PATH ORTHOLAB_BIN_TO_LIB
     ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR})
set_target_properties(ortholab PROPERTIES
  INSTALL_RPATH "$ORIGIN/${ORTHOLAB_BIN_TO_LIB}")

# The JSON Schemas of the files ortholab reads and writes, generated by the
# binary from its field lists (`ortholab schema --out`): the layout the
# Python package's ortholab.schema(kind) reads, installed the same way.
set(ORTHOLAB_SCHEMA_DIR ${CMAKE_BINARY_DIR}/share/ortholab/schemas)
add_custom_command(TARGET ortholab POST_BUILD
  COMMAND $<TARGET_FILE:ortholab> schema --out ${ORTHOLAB_SCHEMA_DIR}
  COMMENT "Writing the JSON Schemas into share/ortholab/schemas"
  VERBATIM)

include(cmake/python.cmake)
include(cmake/link_probes.cmake)
include(cmake/install.cmake)

if(ORTHOLAB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Google Benchmark micro-benchmarks (tests/bench); `ortholab bench` holds the
# whole-run benchmarks whose figures docs/PERFORMANCE.md records.
if(ORTHOLAB_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_executable(ortholab_microbench tests/bench/micro_bench.cc)
  target_link_libraries(ortholab_microbench PRIVATE ortholab_experiment
                                                    benchmark::benchmark)
  ortholab_compile_options(ortholab_microbench)
  if(ORTHOLAB_BUILD_TESTS)
    # A smoke run: every benchmark runs once and finishes.
    add_test(NAME microbench_smoke
             COMMAND ortholab_microbench --benchmark_min_time=0.001
             WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  endif()
endif()
