# SPDX-License-Identifier: MIT
# Reads the architecture table (cmake/architecture.cmake) into global properties and answers questions
# about it: a folder's library, what it uses (transitively) and shows its users, which folder a file or an include belongs
# to. Plain CMake, so the build and the script-mode layering check read the same table.

# One row of the table; see cmake/architecture.cmake. A row may use only rows above it, so the table is
# in dependency order and has no cycle.
function(animera_folder folder)
  cmake_parse_arguments(PARSE_ARGV 1 arg "FLATBUFFERS;PROTOCOL_HEADERS;IDL_TYPES" "DIRECTORY" "USES;HIDES;FILES")
  if(arg_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "architecture: row '${folder}': unknown words ${arg_UNPARSED_ARGUMENTS}")
  endif()
  get_property(folders GLOBAL PROPERTY ANIMERA_FOLDERS)
  if(folder IN_LIST folders)
    message(FATAL_ERROR "architecture: folder '${folder}' has two rows")
  endif()
  foreach(used ${arg_USES} ${arg_HIDES})
    if(NOT used IN_LIST folders)
      message(FATAL_ERROR "architecture: row '${folder}' uses '${used}', which is not a row above it")
    endif()
  endforeach()
  # What the folder may include (its uses and hidden uses, and what those export), and what it exports
  # to the rows that use it (its uses and what they export: never what it hides).
  set(exports "")
  foreach(used ${arg_USES})
    get_property(theirs GLOBAL PROPERTY ANIMERA_EXPORTS_${used})
    list(APPEND exports ${used} ${theirs})
  endforeach()
  list(REMOVE_DUPLICATES exports)
  set(closure ${exports})
  foreach(hidden ${arg_HIDES})
    get_property(theirs GLOBAL PROPERTY ANIMERA_EXPORTS_${hidden})
    list(APPEND closure ${hidden} ${theirs})
  endforeach()
  list(REMOVE_DUPLICATES closure)
  if(NOT arg_DIRECTORY)
    set(arg_DIRECTORY src/${folder})
  endif()
  set_property(GLOBAL APPEND PROPERTY ANIMERA_FOLDERS ${folder})
  set_property(GLOBAL PROPERTY ANIMERA_USES_${folder} ${arg_USES})
  set_property(GLOBAL PROPERTY ANIMERA_HIDES_${folder} ${arg_HIDES})
  set_property(GLOBAL PROPERTY ANIMERA_CLOSURE_${folder} ${closure})
  set_property(GLOBAL PROPERTY ANIMERA_EXPORTS_${folder} ${exports})
  set_property(GLOBAL PROPERTY ANIMERA_FILES_${folder} ${arg_FILES})
  set_property(GLOBAL PROPERTY ANIMERA_DIRECTORY_${folder} ${arg_DIRECTORY})
  set_property(GLOBAL PROPERTY ANIMERA_FLATBUFFERS_${folder} ${arg_FLATBUFFERS})
  set_property(GLOBAL PROPERTY ANIMERA_PROTOCOL_HEADERS_${folder} ${arg_PROTOCOL_HEADERS})
  set_property(GLOBAL PROPERTY ANIMERA_IDL_TYPES_${folder} ${arg_IDL_TYPES})
endfunction()

# The library a folder builds: animera_FOLDER, '/' as '_' (protocols/native: animera_protocols_native).
function(animera_folder_library folder out)
  string(REPLACE "/" "_" name "animera_${folder}")
  set(${out} ${name} PARENT_SCOPE)
endfunction()

# The row whose prefix is the longest that starts PATH, the prefix being its DIRECTORY or its NAME (the
# folder as includes spell it); empty when none does.
function(animera_longest_row path prefix_kind out)
  get_property(folders GLOBAL PROPERTY ANIMERA_FOLDERS)
  set(best "")
  set(best_length 0)
  foreach(folder ${folders})
    set(prefix ${folder})
    if(prefix_kind STREQUAL "DIRECTORY")
      get_property(prefix GLOBAL PROPERTY ANIMERA_DIRECTORY_${folder})
    endif()
    string(LENGTH "${prefix}/" length)
    string(SUBSTRING "${path}" 0 ${length} head)
    if(head STREQUAL "${prefix}/" AND length GREATER best_length)
      set(best ${folder})
      set(best_length ${length})
    endif()
  endforeach()
  set(${out} "${best}" PARENT_SCOPE)
endfunction()

# The folder a file belongs to (a path from the repository's top, e.g. src/protocols/egress.cc): the row
# that names it in FILES, else the row with the longest directory holding it; empty when none does.
function(animera_folder_of_file path out)
  get_property(folders GLOBAL PROPERTY ANIMERA_FOLDERS)
  foreach(folder ${folders})
    get_property(files GLOBAL PROPERTY ANIMERA_FILES_${folder})
    if(path IN_LIST files)
      set(${out} ${folder} PARENT_SCOPE)
      return()
    endif()
  endforeach()
  animera_longest_row("${path}" DIRECTORY owner)
  set(${out} "${owner}" PARENT_SCOPE)
endfunction()

# The folder an include names ("protocols/native/messages.h": protocols/native); empty when none.
function(animera_folder_of_include path out)
  animera_longest_row("${path}" NAME folder)
  set(${out} "${folder}" PARENT_SCOPE)
endfunction()

include(${CMAKE_CURRENT_LIST_DIR}/architecture.cmake)
