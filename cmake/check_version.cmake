# ortholab_check_version(HEADER): fails the configure step unless the
# version in HEADER (include/ortholab/version.h) is PROJECT_VERSION, so the
# package version, the soname and the plugin headers never disagree.
function(ortholab_check_version header)
  file(STRINGS ${header} lines REGEX "^#define ORTHOLAB_VERSION")
  foreach(part MAJOR MINOR PATCH)
    set(${part} "")
    foreach(line ${lines})
      if(line MATCHES "^#define ORTHOLAB_VERSION_${part} +([0-9]+)")
        set(${part} ${CMAKE_MATCH_1})
      endif()
    endforeach()
  endforeach()
  set(text "")
  foreach(line ${lines})
    if(line MATCHES "^#define ORTHOLAB_VERSION +\"([^\"]*)\"")
      set(text ${CMAKE_MATCH_1})
    endif()
  endforeach()
  set(numbers "${MAJOR}.${MINOR}.${PATCH}")
  if(NOT numbers STREQUAL PROJECT_VERSION OR NOT text STREQUAL PROJECT_VERSION)
    message(FATAL_ERROR
      "${header} says ${numbers} (\"${text}\") but project() says "
      "${PROJECT_VERSION}: update one of them")
  endif()
endfunction()
