# SPDX-License-Identifier: MIT
# Mocap systems' software, imitated (emulator.h): one file per system and the table of their rows.
animera_library(emulators emulators.cc
  mocopi.cc
  xsens.cc
  axis.cc
  natnet.cc)
