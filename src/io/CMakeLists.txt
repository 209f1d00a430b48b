# SPDX-License-Identifier: MIT
# Character file formats behind one registry (formats.h), CSV output, and the built-in characters,
# compiled in from characters/ so that every command knows them by name with no file at hand.
set(builtin_characters ${CMAKE_CURRENT_SOURCE_DIR}/characters/humanik.skel ${CMAKE_CURRENT_SOURCE_DIR}/characters/ipi.bvh
    ${CMAKE_CURRENT_SOURCE_DIR}/characters/cmu.bvh ${CMAKE_CURRENT_SOURCE_DIR}/characters/unity.skel)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/embedded_characters.cc
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/embedded_characters.cc "-DFILES=${builtin_characters}"
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  DEPENDS ${builtin_characters} ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  COMMENT "embedding built-in characters"
  VERBATIM)
add_library(animera_io STATIC bvh.cc skeleton_file.cc csv.cc formats.cc ${CMAKE_CURRENT_BINARY_DIR}/embedded_characters.cc)
target_link_libraries(animera_io PUBLIC animera_rig)
