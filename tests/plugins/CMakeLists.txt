# Controller plugins for the plugin tests (tests/registry_test.cc), built
# against the build tree's shared library as an installed package's user
# would build against ortholab::core.
if(TARGET ortholab::core)
  set(ORTHOLAB_TEST_PLUGIN_LINK ortholab::core)
else()
  set(ORTHOLAB_TEST_PLUGIN_LINK ortholab_core)
endif()
set(ORTHOLAB_TEST_PLUGINS good_plugin abi_mismatch_plugin not_a_plugin
                          clash_plugin throwing_plugin reset_throwing_plugin
                          chdir_plugin hostile_text_plugin misbehaving_plugin
                          pd_plugin)
foreach(p ${ORTHOLAB_TEST_PLUGINS})
  add_library(ortholab_test_${p} MODULE ${p}.cc)
  target_link_libraries(ortholab_test_${p} PRIVATE ${ORTHOLAB_TEST_PLUGIN_LINK})
  set_target_properties(ortholab_test_${p} PROPERTIES
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  foreach(target ${ORTHOLAB_TEST_BINARIES})
    add_dependencies(${target} ortholab_test_${p})
  endforeach()
endforeach()
# Plugins whose handshake record differs from the library's in one part
# each (handshake_mismatch_plugin.cc).
foreach(kind json stdlib ortholab short_record)
  set(p handshake_${kind}_plugin)
  string(TOUPPER ${kind} upper)
  add_library(ortholab_test_${p} MODULE handshake_mismatch_plugin.cc)
  target_link_libraries(ortholab_test_${p} PRIVATE ${ORTHOLAB_TEST_PLUGIN_LINK})
  target_compile_definitions(ortholab_test_${p} PRIVATE MISMATCH_${upper}
                             MISMATCH_TYPE="handshake_${kind}")
  set_target_properties(ortholab_test_${p} PROPERTIES
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  foreach(target ${ORTHOLAB_TEST_BINARIES})
    add_dependencies(${target} ortholab_test_${p})
  endforeach()
endforeach()
# A file named like a library that is not one.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/libortholab_test_text.so
     "not an ELF file\n")
foreach(target ${ORTHOLAB_TEST_BINARIES})
  target_compile_definitions(${target} PRIVATE
    ORTHOLAB_TEST_PLUGIN_DIR="${CMAKE_CURRENT_BINARY_DIR}")
endforeach()
