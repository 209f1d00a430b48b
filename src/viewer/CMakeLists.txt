# SPDX-License-Identifier: MIT
# The web viewer: libwebsockets (Debian's libwebsockets-dev) serving the page in page/, compiled in, and
# three.js from Debian's libjs-three, read where the package puts it.
set(ANIMERA_THREE_DIR "/usr/share/javascript/three" CACHE PATH "Debian's libjs-three, served to the viewer's page under /three/")
set(page_files ${CMAKE_CURRENT_SOURCE_DIR}/page/index.html ${CMAKE_CURRENT_SOURCE_DIR}/page/viewer.js
    ${CMAKE_CURRENT_SOURCE_DIR}/page/figure.js ${CMAKE_CURRENT_SOURCE_DIR}/page/panel.js ${CMAKE_CURRENT_SOURCE_DIR}/page/overlay.js ${CMAKE_CURRENT_SOURCE_DIR}/page/mesh.js ${CMAKE_CURRENT_SOURCE_DIR}/page/graphs.js
    ${CMAKE_CURRENT_SOURCE_DIR}/page/viewer.css ${CMAKE_CURRENT_SOURCE_DIR}/page/contacts.js ${CMAKE_CURRENT_SOURCE_DIR}/page/timeline.js)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/page_files.cc
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/page_files.cc "-DFILES=${page_files}"
          -DHEADER=viewer/page_files.h -DTYPE=PageFile -DFUNCTION=PageFiles -DNAMESPACE=animera::viewer
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  DEPENDS ${page_files} ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  COMMENT "embedding the viewer's page"
  VERBATIM)
find_package(PkgConfig REQUIRED)
pkg_check_modules(WEBSOCKETS REQUIRED IMPORTED_TARGET libwebsockets)
animera_library(viewer connection_caps.cc contact_markers.cc gltf_references.cc http_files.cc player_commands.cc view_model.cc viewer.cc ${CMAKE_CURRENT_BINARY_DIR}/page_files.cc)
find_package(nlohmann_json REQUIRED)
target_link_libraries(animera_viewer PRIVATE PkgConfig::WEBSOCKETS nlohmann_json::nlohmann_json)
target_compile_definitions(animera_viewer PUBLIC ANIMERA_THREE_DIR="${ANIMERA_THREE_DIR}")
