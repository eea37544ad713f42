# Link probes: one tiny executable per layer that links the layer's every
# object and nothing but what the layer declares (target_link_libraries).
# The build fails when a layer calls into code it does not declare, e.g.
# src/metrics calling src/experiment or src/experiment calling NLopt.
# tests/check_layering.py checks the declared graph itself.
add_library(ortholab_probe_main OBJECT ${CMAKE_CURRENT_LIST_DIR}/link_probe_main.cc)
set(ORTHOLAB_PROBE_DIR ${CMAKE_BINARY_DIR}/link_probes)

# Object layers: their objects and those of the object layers named after
# them (objects do not propagate through an object library).
function(ortholab_object_probe layer)
  add_executable(ortholab_probe_${layer} $<TARGET_OBJECTS:ortholab_probe_main>)
  set_target_properties(ortholab_probe_${layer} PROPERTIES
                        RUNTIME_OUTPUT_DIRECTORY ${ORTHOLAB_PROBE_DIR})
  target_link_libraries(ortholab_probe_${layer} PRIVATE ${layer} ${ARGN})
endfunction()

# Static layers: the whole archive; its dependencies as declared.
function(ortholab_static_probe layer)
  add_executable(ortholab_probe_${layer} $<TARGET_OBJECTS:ortholab_probe_main>)
  set_target_properties(ortholab_probe_${layer} PROPERTIES
                        RUNTIME_OUTPUT_DIRECTORY ${ORTHOLAB_PROBE_DIR})
  target_link_libraries(ortholab_probe_${layer} PRIVATE
                        "$<LINK_LIBRARY:WHOLE_ARCHIVE,${layer}>")
endfunction()

ortholab_object_probe(ortholab_base)
ortholab_object_probe(ortholab_plant ortholab_base)
ortholab_object_probe(ortholab_qp ortholab_base)
ortholab_object_probe(ortholab_qp_alglib ortholab_qp ortholab_base)
ortholab_object_probe(ortholab_model ortholab_plant ortholab_base)
# ortholab_controllers: checked by libortholab's own -Wl,--no-undefined.
ortholab_static_probe(ortholab_metrics)
ortholab_static_probe(ortholab_experiment)
ortholab_static_probe(ortholab_report)
ortholab_static_probe(ortholab_papers)
ortholab_static_probe(ortholab_sweep)
ortholab_static_probe(ortholab_render)
