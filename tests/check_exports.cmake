# The plugin boundary's size: the ortholab:: symbols libortholab.so exports
# (nm -DC --defined-only), which must stay under LIMIT. Run as
#   cmake -DLIB=libortholab.so -DLIMIT=150 [-DLIST=1] -P check_exports.cmake
# A failure lists them: each new one should be public API (ORTHOLAB_API in
# include/ortholab/), never an internal symbol.
execute_process(COMMAND nm -DC --defined-only ${LIB}
                OUTPUT_VARIABLE out RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "nm failed on ${LIB}")
endif()
string(REPLACE "\n" ";" lines "${out}")
set(exported)
foreach(line ${lines})
  if(line MATCHES "ortholab::")
    list(APPEND exported "${line}")
  endif()
endforeach()
list(LENGTH exported n)
if(LIST OR n GREATER_EQUAL LIMIT)
  foreach(line ${exported})
    message("${line}")
  endforeach()
endif()
if(n GREATER_EQUAL LIMIT)
  message(FATAL_ERROR "${LIB} exports ${n} ortholab:: symbols (limit: under ${LIMIT})")
endif()
message("${LIB} exports ${n} ortholab:: symbols (limit: under ${LIMIT})")
