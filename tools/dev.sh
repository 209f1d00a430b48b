#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# One entry point for a fresh machine: installs what is missing, builds, and runs.
#   tools/dev.sh demo    the main job on the embedded default: the live demo
#   tools/dev.sh test    the whole test suite in the SIMD build, and the retarget's math tests in the
#                        scalar-reference build
#   tools/dev.sh sanitize  the whole test suite under AddressSanitizer and UndefinedBehaviorSanitizer
#   tools/dev.sh fuzz    the libFuzzer targets (docs/fuzzing.md): a Clang build of their own (build-fuzz/),
#                        each target over its seeds and then fuzzing for a few seconds
#   tools/dev.sh fuzz-coverage [CORPORA]  line coverage the fuzz corpora (default build-fuzz's, from
#                        the campaigns) reach in the parsers their targets drive: a build of its own
#                        (build-fuzzcov/) replays each corpus once and llvm-cov reports the parser's files
#   tools/dev.sh build   just the SIMD build (build/)
set -euo pipefail
caller_dir=$PWD  # where relative paths given on the command line start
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
    # The scalar-reference kernel: the retarget's math tests only (tests/CMakeLists.txt says why).
    cmake -S . -B build-scalar -DCMAKE_BUILD_TYPE=Release -DANIMERA_WERROR=ON -DANIMERA_SCALAR_REFERENCE=ON \
      -DANIMERA_BENCHMARKS=OFF >/dev/null
    cmake --build build-scalar -j "$jobs" --target animera_math_tests
    ctest --test-dir build --output-on-failure -j "$jobs"
    ctest --test-dir build-scalar --output-on-failure -j "$jobs"
    ;;
  sanitize)
    # -O1 with line tables only: what the sanitizers' reports need (file:line in each frame), and the build
    # takes about half the time of -O2 -g.
    configure_and_build build-sanitize -DANIMERA_WERROR=ON -DANIMERA_SANITIZE=ON -DANIMERA_BENCHMARKS=OFF \
      -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
      -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG"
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
  fuzz-coverage)
    corpora=build-fuzz/tests/fuzz/corpus
    if [ -n "${2:-}" ]; then corpora=$(cd "$caller_dir" && realpath -m "$2"); fi
    CC=clang CXX=clang++ cmake -S . -B build-fuzzcov -DANIMERA_FUZZ=ON -DANIMERA_FUZZ_COVERAGE=ON \
      -DANIMERA_BENCHMARKS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
    cmake --build build-fuzzcov -j "$jobs" --target animera_fuzz
    llvm=$(clang --version | sed -n 's/.*clang version \([0-9]*\).*/-\1/p' | head -n 1)
    command -v "llvm-cov$llvm" >/dev/null || llvm=""  # the unversioned names, where the versioned are missing
    fuzz=build-fuzzcov/tests/fuzz
    rm -rf "$fuzz/profiles" && mkdir -p "$fuzz/profiles"
    # Each target and the files of the parser it is there for (tests/fuzz/*_fuzz.cc say which).
    while read -r name files; do
      inputs=()
      for dir in "$fuzz/seeds/$name" "$corpora/$name"; do
        if [ -d "$dir" ]; then inputs+=("$dir"); fi
      done
      if [ ${#inputs[@]} -eq 0 ]; then
        echo "== $name: no seeds and no corpus"
        continue
      fi
      count=$(find "${inputs[@]}" -type f | wc -l)
      # A crash or a leak in the replay is a finding: say so, and report what ran before it.
      if ! LLVM_PROFILE_FILE="$fuzz/profiles/$name.profraw" "$fuzz/fuzz_$name" -runs=0 -rss_limit_mb=4096 -timeout=60 \
          -artifact_prefix="$fuzz/profiles/$name-" "${inputs[@]}" </dev/null >"$fuzz/profiles/$name.log" 2>&1; then
        echo "== $name: the replay failed, see $fuzz/profiles/$name.log"
      fi
      [ -f "$fuzz/profiles/$name.profraw" ] || continue
      "llvm-profdata$llvm" merge -sparse "$fuzz/profiles/$name.profraw" -o "$fuzz/profiles/$name.profdata"
      echo "== $name: $count inputs"
      # shellcheck disable=SC2086 # the file list is words
      "llvm-cov$llvm" report "$fuzz/fuzz_$name" -instr-profile="$fuzz/profiles/$name.profdata" $files |
        awk 'NR > 2 && !/^-/ { printf "  %-38s lines %5s, %5s missed: %7s; branches %5s, %5s missed: %7s\n", $1, $8, $9, $10, $11, $12, $13 }'
    done <<'TARGETS'
native src/protocols/native/decoder.cc src/protocols/native/messages.cc src/protocols/ingress.cc src/protocols/shared_key/shared_key.cc src/engine/engine.cc src/engine/streams.cc src/engine/outputs.cc src/engine/subscriptions.cc src/engine/admission.cc src/engine/answers.cc src/engine/destinations.cc src/engine/outbox.cc src/engine/address_tokens.cc
vmc src/protocols/osc/osc.cc src/protocols/vmc/decoder.cc src/protocols/vmc/humanoid.cc
bvh src/io/bvh.cc src/io/bvh_channels.cc src/io/bvh_writer.cc
skel src/io/skeleton_file.cc
server_config src/server/config.cc
joint_map src/rig/joint_map.cc
recording src/tools/recording.cc
character src/io/formats.cc src/io/bvh.cc src/io/skeleton_file.cc src/io/glb.cc src/io/gltf.cc src/io/gltf_accessors.cc src/io/gltf_nodes.cc src/io/gltf_skin.cc src/io/gltf_vrm.cc src/io/key_sampling.cc src/io/scene.cc src/io/scene_settings.cc src/io/scene_take.cc
TARGETS
    ;;
  *)
    echo "usage: tools/dev.sh demo|test|sanitize|fuzz|fuzz-coverage|build" >&2
    exit 2
    ;;
esac
