#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Installs the Debian packages the build, the tests and the demo need. For the tests: assimp-testmodels
# (real captures, glTF and FBX files, broken ones among them), castle-game-engine-doc (a glTF humanoid
# avatar), python3-liblo (an OSC implementation we did not write, which the VMC tests check ours against),
# python3-cryptography (OpenSSL's ChaCha20-Poly1305, which the shared key's known answers are checked against).
# For the fuzz build (tools/dev.sh fuzz): clang and its runtimes with libFuzzer (libclang-rt-14-dev on
# Debian 12, whose clang is 14).
# nlohmann-json3-dev: the JSON the glTF writer edits (src/io), and the viewer's JSON feed read in its C++ test.
# Rokoko Studio's stream (src/protocols/rokoko, src/emulators): libsimdjson-dev (its JSON, read without
# allocating), liblz4-dev (its LZ4 frames).
# The web viewer: libwebsockets-dev (its HTTP and WebSocket server), libjs-three (three.js, served to the
# page from the package); for its tests, chromium (the headless browser the page is tested in).
# The DDS output (src/protocols/dds): cyclonedds-dev (Eclipse Cyclone DDS), cyclonedds-tools (idlc, which
# generates the pose topic's C code from protocol/pose.idl in the build; ddsperf).
# Safe to run again: it installs only what is missing, and does nothing when everything is there.
set -euo pipefail

packages=(
  cmake g++ make pkg-config
  libglm-dev libuv1-dev libflatbuffers-dev flatbuffers-compiler libsodium-dev
  libgtest-dev libbenchmark-dev
  libtinygltf-dev libassimp-dev nlohmann-json3-dev zlib1g-dev
  libsimdjson-dev liblz4-dev
  assimp-testmodels castle-game-engine-doc
  python3-liblo python3-cryptography
  clang libclang-rt-14-dev
  libwebsockets-dev libjs-three chromium
  cyclonedds-dev cyclonedds-tools
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "setup: installing ${missing[*]}"
sudo=""
[ "$(id -u)" -ne 0 ] && sudo="sudo"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
