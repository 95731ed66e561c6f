include(GoogleTest)

add_subdirectory(shared)
add_subdirectory(protocol)
add_subdirectory(server)
add_subdirectory(reference)
add_subdirectory(client)
add_subdirectory(clustering)
add_subdirectory(gl45)
add_subdirectory(integration)
add_subdirectory(media)
add_subdirectory(net)

# The committed Cornell box is exactly what the generator writes.
add_test(NAME scenes.cornell_matches_generator
         COMMAND ${CMAKE_COMMAND} -DGENERATOR=$<TARGET_FILE:lightwire-scenegen> -DSCENE=cornell
                 -DREFERENCE_DIR=${CMAKE_SOURCE_DIR}/scenes/cornell -DWORK_DIR=${CMAKE_BINARY_DIR}/scenegen-check
                 -P ${CMAKE_SOURCE_DIR}/scenes/check_generated.cmake)
