# SPDX-License-Identifier: MIT
# The engine: poses in, retargeted frames out, in no protocol's terms. No sockets, no event loop.
# libsodium: the keyed MAC of address tokens (address_tokens.h).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
animera_library(engine engine.cc streams.cc outputs.cc subscriptions.cc admission.cc answers.cc destinations.cc outbox.cc
  address_tokens.cc pose_board.cc contact_track.cc)
target_link_libraries(animera_engine PRIVATE PkgConfig::SODIUM)
