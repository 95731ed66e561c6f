# Regenerates a committed scene and fails if it differs from the committed files byte for byte.
#   cmake -DGENERATOR=<lightwire-scenegen> -DSCENE=cornell -DREFERENCE_DIR=<src>/scenes/cornell
#         -DWORK_DIR=<scratch dir> -P scenes/check_generated.cmake
foreach(_var GENERATOR SCENE REFERENCE_DIR WORK_DIR)
  if(NOT DEFINED ${_var})
    message(FATAL_ERROR "check_generated.cmake: -D${_var}=... is required")
  endif()
endforeach()
file(REMOVE_RECURSE ${WORK_DIR})
execute_process(COMMAND ${GENERATOR} --scene ${SCENE} --out ${WORK_DIR} RESULT_VARIABLE _rc)
if(NOT _rc EQUAL 0)
  message(FATAL_ERROR "${GENERATOR} --scene ${SCENE} failed (${_rc})")
endif()
foreach(_ext gltf bin lightwire.json)
  execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files ${REFERENCE_DIR}/${SCENE}.${_ext} ${WORK_DIR}/${SCENE}.${_ext}
                  RESULT_VARIABLE _diff)
  if(NOT _diff EQUAL 0)
    message(FATAL_ERROR "${REFERENCE_DIR}/${SCENE}.${_ext} differs from freshly generated output; "
                        "regenerate with: lightwire-scenegen --scene ${SCENE} --out ${REFERENCE_DIR}")
  endif()
endforeach()
message(STATUS "${SCENE}: committed files match the generator")
