# SPDX-License-Identifier: MIT
# Rokoko Studio Live in: JSON v3 scene frames, LZ4-framed (liblz4's block functions, Debian's liblz4-dev) or
# plain, read with simdjson's On-Demand API (Debian's libsimdjson-dev).
find_package(simdjson REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
animera_library(protocols/rokoko decoder.cc payload.cc lz4_frame.cc scene_reader.cc actor_skeleton.cc local_rotations.cc)
target_link_libraries(animera_protocols_rokoko PRIVATE simdjson::simdjson PkgConfig::LZ4)
