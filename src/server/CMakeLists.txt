# SPDX-License-Identifier: MIT
# The server shell: its configuration, and the engine on a libuv event loop: listening sockets with the
# registry's decoders, the send path, the delivery clock, the run modes, background work, stats.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBUV REQUIRED IMPORTED_TARGET libuv)
animera_library(server config.cc server.cc sockets.cc send_path.cc delivery_clock.cc run_modes.cc background.cc worker_pool.cc realtime.cc
  stats_report.cc fast_path_waker.cc)
target_link_libraries(animera_server PUBLIC PkgConfig::LIBUV)
