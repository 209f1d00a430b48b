# SPDX-License-Identifier: MIT
# Script mode: reads the linker's map of client_only (a program that links animera_client alone) and
# fails if its link line loaded a character file format: animera_io, assimp, TinyGLTF, draco or minizip.
#   cmake -DMAP=client_only.map -P client_closure.cmake
if(NOT EXISTS "${MAP}")
  message(FATAL_ERROR "client link closure: no linker map at '${MAP}' (is client_only built?)")
endif()
file(STRINGS ${MAP} loaded REGEX "^LOAD ")
if(NOT loaded MATCHES "libanimera_client\\.a")
  message(FATAL_ERROR "client link closure: ${MAP} loads no libanimera_client.a, so it is not the client's map")
endif()
set(formats "")
foreach(line ${loaded})
  string(TOLOWER "${line}" lower)
  if(lower MATCHES "animera_io|assimp|tinygltf|draco|minizip")
    string(APPEND formats "\n  ${line}")
  endif()
endforeach()
if(formats)
  message(FATAL_ERROR "client link closure: a program on animera_client alone links character file formats:${formats}")
endif()
list(LENGTH loaded count)
message(STATUS "client link closure: ${count} inputs, no character file format among them")
