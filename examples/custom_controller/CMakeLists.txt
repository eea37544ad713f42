# An ortholab controller plugin built outside ortholab's tree, against an
# installed ortholab: cmake -S . -B build -DCMAKE_PREFIX_PATH=<prefix>.
cmake_minimum_required(VERSION 3.16)
project(pi_force_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(ortholab 0.2 CONFIG REQUIRED)

# MODULE: a library ortholab loads with dlopen (build/libpi_force.so).
add_library(pi_force MODULE pi_force.cc)
target_link_libraries(pi_force PRIVATE ortholab::core)
# ortholab's executable links its code statically; a plugin brings
# libortholab.so itself and finds it through its RUNPATH (the build tree's
# by default; installed, the folder it was linked from).
set_target_properties(pi_force PROPERTIES INSTALL_RPATH_USE_LINK_PATH TRUE)
