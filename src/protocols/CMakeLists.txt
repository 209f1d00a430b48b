# SPDX-License-Identifier: MIT
# The seams (ingress.h, egress.h, control.h) and the protocols behind them: native (our FlatBuffers
# messages, protocol/), osc, vmc. No sockets here. libsodium: the shared key's tags (shared_key.h).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
add_library(animera_protocols STATIC
  drop_reason.cc
  sequence.cc
  shared_key.cc
  ingress.cc
  registry/output_formats.cc
  registry/listeners.cc
  native/messages.cc
  native/decoder.cc
  native/frame_encoder.cc
  osc/osc.cc
  vmc/humanoid.cc
  vmc/encoder.cc
  vmc/decoder.cc
)
target_link_libraries(animera_protocols PUBLIC animera_io animera_net animera_protocol animera_timing PRIVATE PkgConfig::SODIUM)
