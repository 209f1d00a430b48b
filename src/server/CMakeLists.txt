# SPDX-License-Identifier: MIT
# The server shell: its configuration, and the engine on a libuv event loop with one decoder per socket.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBUV REQUIRED IMPORTED_TARGET libuv)
animera_library(server config.cc server.cc fast_path_waker.cc)
target_link_libraries(animera_server PUBLIC PkgConfig::LIBUV)
