# The Python package (docs/python.md): the pybind11 module ortholab._ortholab
# (src/python/) beside the pure-Python half (python/ortholab/*.py).
#   build tree: BUILD/python/ortholab/ (PYTHONPATH=BUILD/python)
#   installed:  P/lib/python3/dist-packages/ortholab/ (Debian's python3 reads
#               /usr/local/lib/python3/dist-packages for the default prefix)
# ON by default when pybind11 (pybind11-dev) is found; the sanitizer trees
# turn it off.
find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
if(Python3_FOUND)
  find_package(pybind11 CONFIG QUIET)
endif()
if(pybind11_FOUND)
  set(ORTHOLAB_PYTHON_DEFAULT ON)
else()
  set(ORTHOLAB_PYTHON_DEFAULT OFF)
endif()
option(ORTHOLAB_BUILD_PYTHON "Build the Python package (pybind11)"
       ${ORTHOLAB_PYTHON_DEFAULT})
set(ORTHOLAB_INSTALL_PYTHONDIR "lib/python3/dist-packages" CACHE STRING
    "Where the ortholab Python package is installed, relative to the prefix")

if(ORTHOLAB_BUILD_PYTHON)
  if(NOT pybind11_FOUND)
    message(FATAL_ERROR
      "ORTHOLAB_BUILD_PYTHON needs pybind11: apt-get install pybind11-dev")
  endif()
  # The module links the static layers, so they are position independent.
  set_target_properties(ortholab_metrics ortholab_experiment ortholab_report
    ortholab_papers ortholab_sweep PROPERTIES POSITION_INDEPENDENT_CODE ON)
  set(ORTHOLAB_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/ortholab)
  file(GLOB ORTHOLAB_PYTHON_SOURCES CONFIGURE_DEPENDS
       ${CMAKE_SOURCE_DIR}/src/python/*.cc)
  pybind11_add_module(ortholab_pymodule MODULE NO_EXTRAS
                      ${ORTHOLAB_PYTHON_SOURCES})
  target_link_libraries(ortholab_pymodule PRIVATE ortholab_sweep)
  set_target_properties(ortholab_pymodule PROPERTIES
    OUTPUT_NAME _ortholab
    LIBRARY_OUTPUT_DIRECTORY ${ORTHOLAB_PYTHON_DIR})
  ortholab_compile_options(ortholab_pymodule)
  # The pure-Python files beside it, and the ALGLIB module where
  # AlglibModulePaths (beside the binary holding the code) looks.
  file(GLOB ORTHOLAB_PYTHON_FILES CONFIGURE_DEPENDS
       ${CMAKE_SOURCE_DIR}/python/ortholab/*.py)
  add_custom_command(TARGET ortholab_pymodule POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${ORTHOLAB_PYTHON_FILES}
            $<TARGET_FILE:ortholab_alglib> ${ORTHOLAB_PYTHON_DIR}
    VERBATIM)
  add_custom_target(ortholab_python_files ALL
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${ORTHOLAB_PYTHON_FILES}
            ${ORTHOLAB_PYTHON_DIR}
    DEPENDS ${ORTHOLAB_PYTHON_FILES} VERBATIM)
  add_dependencies(ortholab_pymodule ortholab_python_files ortholab_alglib)
  install(TARGETS ortholab_pymodule
          LIBRARY DESTINATION ${ORTHOLAB_INSTALL_PYTHONDIR}/ortholab)
  install(TARGETS ortholab_alglib
          LIBRARY DESTINATION ${ORTHOLAB_INSTALL_PYTHONDIR}/ortholab)
  install(FILES ${ORTHOLAB_PYTHON_FILES}
          DESTINATION ${ORTHOLAB_INSTALL_PYTHONDIR}/ortholab)
endif()
