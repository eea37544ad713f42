# cmake --install BUILD --prefix P:
#   P/bin/ortholab, P/lib/libortholab.so*, P/lib/libortholab_alglib.so (the
#   ALGLIB module, loaded on demand), P/include/ortholab/*.h,
#   P/lib/cmake/ortholab/ (find_package(ortholab CONFIG): ortholab::core,
#   ortholab::ortholab), P/share/ortholab/ (models, experiments, analysis,
#   scripts, docs: what DataDir() finds from ../share/ortholab).
include(CMakePackageConfigHelpers)

set(ORTHOLAB_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/ortholab)
set(ORTHOLAB_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/ortholab)

install(TARGETS ortholab_core ortholab EXPORT ortholabTargets
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
# The ALGLIB module, beside libortholab where AlglibModulePath looks.
install(TARGETS ortholab_alglib LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
# The Python controller module, found the same way (controllers/plugins.h).
# It finds the pure-Python ortholab.controller under LIBDIR/python3/
# dist-packages beside it (PackageDirs, src/pyplugin/python_controller.cc).
if(TARGET ortholab_python)
  install(TARGETS ortholab_python LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(FILES ${CMAKE_SOURCE_DIR}/python/ortholab/controller.py
          DESTINATION ${CMAKE_INSTALL_LIBDIR}/python3/dist-packages/ortholab)
endif()
install(DIRECTORY ${CMAKE_SOURCE_DIR}/include/ortholab
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
  FILES_MATCHING PATTERN "*.h")

install(EXPORT ortholabTargets NAMESPACE ortholab::
  DESTINATION ${ORTHOLAB_INSTALL_CMAKEDIR})
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/ortholabConfig.cmake.in
  ${CMAKE_BINARY_DIR}/ortholabConfig.cmake
  INSTALL_DESTINATION ${ORTHOLAB_INSTALL_CMAKEDIR}
  PATH_VARS ORTHOLAB_INSTALL_DATADIR)
# Pre-1.0 a minor release may break the API, so only the same minor matches.
write_basic_package_version_file(${CMAKE_BINARY_DIR}/ortholabConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/ortholabConfig.cmake
              ${CMAKE_BINARY_DIR}/ortholabConfigVersion.cmake
  DESTINATION ${ORTHOLAB_INSTALL_CMAKEDIR})

# Data: the same layout as the source tree, so specs resolve "mjcf/..." by
# walking up from share/ortholab/experiments/ as they do in a checkout.
install(DIRECTORY ${CMAKE_SOURCE_DIR}/mjcf ${CMAKE_SOURCE_DIR}/experiments
                  ${CMAKE_SOURCE_DIR}/docs
  DESTINATION ${ORTHOLAB_INSTALL_DATADIR})
# Out-of-tree examples (a controller plugin built against the prefix).
if(EXISTS ${CMAKE_SOURCE_DIR}/examples)
  install(DIRECTORY ${CMAKE_SOURCE_DIR}/examples
    DESTINATION ${ORTHOLAB_INSTALL_DATADIR} PATTERN build EXCLUDE)
endif()
install(FILES ${CMAKE_SOURCE_DIR}/README.md
  DESTINATION ${ORTHOLAB_INSTALL_DATADIR})
install(FILES ${CMAKE_SOURCE_DIR}/analysis/README.md
  DESTINATION ${ORTHOLAB_INSTALL_DATADIR}/analysis)
install(PROGRAMS ${CMAKE_SOURCE_DIR}/analysis/ortholab_plot.py
  DESTINATION ${ORTHOLAB_INSTALL_DATADIR}/analysis)
install(FILES ${CMAKE_SOURCE_DIR}/analysis/plot_data.py
              ${CMAKE_SOURCE_DIR}/analysis/plot_runs.py
              ${CMAKE_SOURCE_DIR}/analysis/plot_sweeps.py
  DESTINATION ${ORTHOLAB_INSTALL_DATADIR}/analysis)
# scripts/plot finds ../analysis beside itself; run-experiments finds
# ../../../bin/ortholab when installed.
install(PROGRAMS ${CMAKE_SOURCE_DIR}/scripts/plot
                 ${CMAKE_SOURCE_DIR}/scripts/run-experiments
  DESTINATION ${ORTHOLAB_INSTALL_DATADIR}/scripts)

# The JSON Schemas the build wrote (ortholab schema --out; CMakeLists.txt).
install(DIRECTORY ${CMAKE_BINARY_DIR}/share/ortholab/schemas
        DESTINATION ${ORTHOLAB_INSTALL_DATADIR})
