# SPDX-License-Identifier: MIT
# Mocap systems' software, imitated (emulator.h): one file per system and the table of their rows.
animera_library(emulators emulators.cc
  mocopi.cc
  xsens.cc
  axis.cc
  natnet.cc
  rokoko.cc)
# Rokoko Studio's LZ4 frames (liblz4, Debian's liblz4-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
target_link_libraries(animera_emulators PRIVATE PkgConfig::LZ4)
