cmake_minimum_required(VERSION 3.16)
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

find_package(mujoco REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(NLopt REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
find_package(ZLIB REQUIRED)
# ALGLIB (libalglib-dev, reference QP backend): Debian ships no CMake or
# pkg-config file, only the library and headers in libalglib/.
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
set(ORTHOLAB_GEN_DIR ${CMAKE_BINARY_DIR}/generated)
add_custom_target(ortholab_version_header
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR}
          -DOUT=${ORTHOLAB_GEN_DIR}/ortholab_version.h
          -DVERSION=${PROJECT_VERSION}
          -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${ORTHOLAB_GEN_DIR}/ortholab_version.h)

file(GLOB ORTHOLAB_CORE_SOURCES CONFIGURE_DEPENDS
  src/core/*.cc src/plant/*.cc src/controllers/*.cc src/controllers/qp/*.cc
  src/experiment/*.cc
  src/metrics/*.cc src/report/*.cc src/sweep/*.cc src/render/*.cc)
add_library(ortholab_core STATIC ${ORTHOLAB_CORE_SOURCES})
add_dependencies(ortholab_core ortholab_version_header)
target_include_directories(ortholab_core PUBLIC ${CMAKE_SOURCE_DIR}/include
                                               ${CMAKE_SOURCE_DIR}/src
                                               ${ORTHOLAB_GEN_DIR})
target_link_libraries(ortholab_core PUBLIC ${CMAKE_DL_LIBS})
target_link_libraries(ortholab_core PUBLIC mujoco::mujoco Eigen3::Eigen
                                           nlohmann_json::nlohmann_json
                                           Threads::Threads
                                           ${ORTHOLAB_NLOPT_TARGET})
# Headless rendering (src/render): MuJoCo's renderer loads GL through OSMesa.
target_link_libraries(ortholab_core PUBLIC PkgConfig::OSMESA)
# --frames DIR writes PNG frames (zlib: compress2, crc32).
target_link_libraries(ortholab_core PUBLIC ZLIB::ZLIB)
target_include_directories(ortholab_core SYSTEM PUBLIC ${ALGLIB_INCLUDE_DIR})
target_link_libraries(ortholab_core PUBLIC ${ALGLIB_LIBRARY})
target_compile_definitions(ortholab_core PUBLIC
  ORTHOLAB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_compile_options(ortholab_core PRIVATE -Wall -Wextra)

file(GLOB ORTHOLAB_APP_SOURCES CONFIGURE_DEPENDS src/app/*.cc)
add_executable(ortholab ${ORTHOLAB_APP_SOURCES})
target_link_libraries(ortholab PRIVATE ortholab_core CLI11::CLI11)
target_compile_options(ortholab PRIVATE -Wall -Wextra)

if(ORTHOLAB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
