# SPDX-License-Identifier: MIT
# The shared key's tags on native datagrams (libsodium's XChaCha20-Poly1305), for the shell and clients.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
animera_library(protocols/shared_key shared_key.cc replay_guard.cc)
target_link_libraries(animera_protocols_shared_key PRIVATE PkgConfig::SODIUM)
