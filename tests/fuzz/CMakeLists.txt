# Fuzz targets (docs/reliability.md). Each target is built twice:
#  * fuzz_<name>_replay (every build): the target with replay_main.cc, run by
#    ctest over its kept inputs (tests/fuzz/corpus/<name>: crashes found
#    earlier and hand seeds) and the shipped files of its kind;
#  * fuzz_<name> (ORTHOLAB_FUZZ=ON, clang): the libFuzzer binary that
#    scripts/test-fuzz runs for a fixed number of inputs.
set(ORTHOLAB_FUZZ_TARGETS spec sweep csv thresholds results mjcf uncertainty
                           tune)
ortholab_write_build_tree_marker(${CMAKE_CURRENT_BINARY_DIR})

foreach(name ${ORTHOLAB_FUZZ_TARGETS})
  set(src ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${name}.cc)
  add_executable(fuzz_${name}_replay ${src}
                 ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cc)
  target_link_libraries(fuzz_${name}_replay PRIVATE ortholab_render
                                                    ortholab_sweep
                                                    ortholab_papers)
  if(ORTHOLAB_FUZZ)
    add_executable(fuzz_${name} ${src})
    target_link_libraries(fuzz_${name} PRIVATE ortholab_render ortholab_sweep
                                               ortholab_papers)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()

set(E ${CMAKE_SOURCE_DIR}/experiments)
set(C ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
file(GLOB ORTHOLAB_SHIPPED_SPECS ${E}/*.json ${E}/paper_a/*.json
     ${E}/paper_b/*.json ${CMAKE_SOURCE_DIR}/examples/*/*.json)
file(GLOB ORTHOLAB_SHIPPED_SWEEPS ${E}/*sweep*.json ${E}/paper_b/*sweep*.json
     ${CMAKE_SOURCE_DIR}/examples/*/*sweep*.json)
file(GLOB ORTHOLAB_SHIPPED_THRESHOLDS ${E}/thresholds.json
     ${CMAKE_SOURCE_DIR}/examples/*/thresholds.json)
add_test(NAME fuzz_spec_regressions
         COMMAND fuzz_spec_replay ${C}/spec ${ORTHOLAB_SHIPPED_SPECS})
add_test(NAME fuzz_sweep_regressions
         COMMAND fuzz_sweep_replay ${C}/sweep ${ORTHOLAB_SHIPPED_SWEEPS})
add_test(NAME fuzz_csv_regressions COMMAND fuzz_csv_replay ${C}/csv)
add_test(NAME fuzz_thresholds_regressions
         COMMAND fuzz_thresholds_replay ${C}/thresholds
                 ${ORTHOLAB_SHIPPED_THRESHOLDS})
add_test(NAME fuzz_uncertainty_regressions
         COMMAND fuzz_uncertainty_replay ${C}/uncertainty)
add_test(NAME fuzz_tune_regressions COMMAND fuzz_tune_replay ${C}/tune)
add_test(NAME fuzz_results_regressions
         COMMAND fuzz_results_replay ${C}/results)
file(GLOB ORTHOLAB_SHIPPED_MJCF ${CMAKE_SOURCE_DIR}/mjcf/*.xml)
add_test(NAME fuzz_mjcf_regressions
         COMMAND fuzz_mjcf_replay ${C}/mjcf ${ORTHOLAB_SHIPPED_MJCF})
