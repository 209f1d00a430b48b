# SPDX-License-Identifier: MIT
#
# One library per folder, each depending only on folders before it in this order (checked by the
# `layering` test, tests/CMakeLists.txt):
#   base, math, kernel, rig, io, net, protocols, engine, server, client, tools, cli
# base..io are the core: no networking and no event library.
foreach(folder base math kernel rig io net protocols engine server client tools cli)
  add_subdirectory(${folder})
endforeach()
