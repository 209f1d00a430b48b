# SPDX-License-Identifier: MIT
#
# One library per folder, each depending only on folders before it in this order (checked by every
# build, below, and by the `layering` test):
#   base, math, timing, kernel, rig, io, net, protocols, engine, server, viewer, client, tools, cli
# base..io are the core: no networking and no event library.
foreach(folder base math timing kernel rig io net protocols engine server viewer client tools cli)
  add_subdirectory(${folder})
endforeach()

# The order is checked on every build: an include that goes against it fails the build.
file(GLOB_RECURSE animera_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/layering.ok
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR} -P ${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake
  COMMAND ${CMAKE_COMMAND} -E touch ${CMAKE_CURRENT_BINARY_DIR}/layering.ok
  DEPENDS ${animera_sources} ${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake
  COMMENT "checking the folder order"
  VERBATIM)
add_custom_target(animera_layering ALL DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/layering.ok)
