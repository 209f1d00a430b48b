#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# One entry point for a fresh machine: installs what is missing, builds, and runs.
#   tools/dev.sh demo    the main job on the embedded default: the live demo
#   tools/dev.sh test    the whole test suite, in the SIMD build and in the scalar-reference build
#   tools/dev.sh sanitize  the whole test suite under AddressSanitizer and UndefinedBehaviorSanitizer
#   tools/dev.sh fuzz    the libFuzzer targets (docs/fuzzing.md): a Clang build of their own (build-fuzz/),
#                        each target over its seeds and then fuzzing for a few seconds
#   tools/dev.sh build   just the SIMD build (build/)
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh

jobs=$(nproc 2>/dev/null || echo 2)
captures=/usr/share/assimp/models/BVH

configure_and_build() {  # dir, extra cmake args...
  local dir=$1; shift
  cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
  cmake --build "$dir" -j "$jobs"
}

case "${1:-}" in
  build)
    configure_and_build build
    ;;
  demo)
    configure_and_build build
    # The live path for ten seconds: server, the player streaming a real CMU capture, and a subscriber
    # whose character's joint names, axes and chain lengths all differ from the source.
    build/src/animera demo --seconds 10 --capture "$captures/01_01.bvh"
    ;;
  test)
    configure_and_build build -DANIMERA_WERROR=ON
    configure_and_build build-scalar -DANIMERA_WERROR=ON -DANIMERA_SCALAR_REFERENCE=ON -DANIMERA_BENCHMARKS=OFF
    ctest --test-dir build --output-on-failure -j "$jobs"
    ctest --test-dir build-scalar --output-on-failure -j "$jobs"
    ;;
  sanitize)
    configure_and_build build-sanitize -DANIMERA_WERROR=ON -DANIMERA_SANITIZE=ON -DANIMERA_BENCHMARKS=OFF \
      -DCMAKE_BUILD_TYPE=RelWithDebInfo
    ctest --test-dir build-sanitize --output-on-failure -j "$jobs"
    ;;
  fuzz)
    # Instrumented and sanitized throughout (cmake/fuzzing.cmake); warnings are not errors here, as the
    # project's warning set is tuned for GCC. Only the fuzzers and their seeds are built (animera_fuzz):
    # the unit tests already ran in the other builds.
    CC=clang CXX=clang++ cmake -S . -B build-fuzz -DANIMERA_FUZZ=ON -DANIMERA_BENCHMARKS=OFF \
      -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
    cmake --build build-fuzz -j "$jobs" --target animera_fuzz
    ctest --test-dir build-fuzz -L '^fuzz$' --output-on-failure -j "$jobs"
    ;;
  *)
    echo "usage: tools/dev.sh demo|test|sanitize|fuzz|build" >&2
    exit 2
    ;;
esac
