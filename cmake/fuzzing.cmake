# SPDX-License-Identifier: MIT
# The fuzz build (ANIMERA_FUZZ, tests/fuzz, docs/fuzzing.md): every library is compiled with libFuzzer's
# coverage instrumentation, AddressSanitizer and UndefinedBehaviorSanitizer, so a fuzz target is guided
# by the branches of the parser it drives and stops at the first memory error or undefined behaviour.
# Included once, from tests/fuzz/CMakeLists.txt.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "ANIMERA_FUZZ needs Clang and its libFuzzer runtime (Debian: clang, libclang-rt-14-dev); "
                      "configure a separate build with CC=clang CXX=clang++")
endif()

# On animera_flags, the interface library every target links. Interface properties are read when the
# build files are generated, after the whole tree is configured, so these reach the libraries added
# before this file as well. Asserts stay on whatever the build type (-UNDEBUG): the frame path's
# contracts are asserts, and a fuzz input that breaks one is a finding. Programs other than the fuzz targets link the sanitizers alone; their
# coverage hooks resolve to the sanitizer runtime's no-op defaults.
target_compile_options(animera_flags INTERFACE -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
  -fno-omit-frame-pointer -gline-tables-only -UNDEBUG)
target_link_options(animera_flags INTERFACE -fsanitize=address,undefined)
# FlatBuffers' own asserts stay off, as in the other builds: src/protocols/native/frame_encoder.cc asks
# ForceVectorAlignment for 64 bytes, past FlatBuffers' FLATBUFFERS_MAX_ALIGNMENT (32), which FlatBuffers
# asserts against, so with them on every native output would abort as it is built (docs/fuzzing.md).
target_compile_definitions(animera_flags INTERFACE "FLATBUFFERS_ASSERT=(void)")
# Warnings this build does not need to repeat: GCC-only options set in other folders (blocks_avx512.cc's
# -Wno-maybe-uninitialized) are unknown to Clang.
target_compile_options(animera_flags INTERFACE -Wno-unknown-warning-option)

# ANIMERA_FUZZ_COVERAGE (tools/dev.sh fuzz-coverage): also compiled for llvm-cov's source-based
# coverage, so replaying a corpus tells which lines of the parsers it reached.
if(ANIMERA_FUZZ_COVERAGE)
  target_compile_options(animera_flags INTERFACE -fprofile-instr-generate -fcoverage-mapping)
  target_link_options(animera_flags INTERFACE -fprofile-instr-generate)  # every program, the fuzzers too
endif()

# animera_fuzz_target(NAME SOURCES... [LIBS libs...] [DICT file]): the fuzzer fuzz_NAME and its ctest
# fuzz.NAME, which runs it over its seeds (seeds/NAME, made by the animera_fuzz_seeds target) and any
# saved crash inputs (tests/fuzz/crashes/NAME), then fuzzes for ANIMERA_FUZZ_SECONDS.
set(ANIMERA_FUZZ_SECONDS 10 CACHE STRING "How long each fuzz.* ctest fuzzes after replaying its corpus")
function(animera_fuzz_target name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "DICT" "SOURCES;LIBS;ARGS")
  add_executable(fuzz_${name} ${arg_SOURCES})
  target_link_libraries(fuzz_${name} PRIVATE ${arg_LIBS})
  target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  set(corpus ${CMAKE_CURRENT_BINARY_DIR}/corpus/${name})
  set(options -max_total_time=${ANIMERA_FUZZ_SECONDS} -print_final_stats=1 -timeout=10 -rss_limit_mb=2048
      -create_missing_dirs=1
      -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/artifacts/${name}- ${arg_ARGS})
  if(arg_DICT)
    list(APPEND options -dict=${CMAKE_CURRENT_SOURCE_DIR}/${arg_DICT})
  endif()
  set(regressions)
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/crashes/${name})
    set(regressions ${CMAKE_CURRENT_SOURCE_DIR}/crashes/${name})
  endif()
  # New inputs go to the first directory (corpus/NAME, kept between runs); the seeds stay as generated.
  add_test(NAME fuzz.${name}
    COMMAND fuzz_${name} ${options} ${corpus} ${CMAKE_CURRENT_BINARY_DIR}/seeds/${name} ${regressions})
  # UBSan's reports carry a stack, as AddressSanitizer's do.
  set_tests_properties(fuzz.${name} PROPERTIES TIMEOUT 600 LABELS fuzz ENVIRONMENT "UBSAN_OPTIONS=print_stacktrace=1")
endfunction()

# tests/CMakeLists.txt's animera_test_allocations links no animera_flags, so it is compiled in the
# compiler's default dialect: gnu++17 for GCC 12, but gnu++14 for Clang 14, which has no
# std::align_val_t. Given C++20 here, so that the fuzz build compiles the whole project.
if(TARGET animera_test_allocations)
  set_property(TARGET animera_test_allocations PROPERTY CXX_STANDARD 20)
endif()
