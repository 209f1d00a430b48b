# SPDX-License-Identifier: MIT
# The engine: poses in, retargeted frames out, in no protocol's terms. No sockets, no event loop.
add_library(animera_engine STATIC engine.cc)
target_link_libraries(animera_engine PUBLIC animera_protocols)
