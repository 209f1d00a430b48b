# SPDX-License-Identifier: MIT
cmake_minimum_required(VERSION 3.20)
project(AnimeraMera VERSION 0.4.0 LANGUAGES CXX)

option(ANIMERA_SCALAR_REFERENCE "Build only the scalar reference kernel (no SIMD)" OFF)
option(ANIMERA_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ANIMERA_BENCHMARKS "Build the Google Benchmark programs" ON)
option(ANIMERA_WERROR "Treat compiler warnings as errors" OFF)
option(ANIMERA_FUZZ "Build the libFuzzer targets in tests/fuzz (Clang; instruments and sanitizes everything)" OFF)
option(ANIMERA_FUZZ_COVERAGE "With ANIMERA_FUZZ: also instrument for llvm-cov line coverage (tools/dev.sh fuzz-coverage)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

message(STATUS "AnimeraMera ${PROJECT_VERSION} (${CMAKE_BUILD_TYPE})")
message(STATUS "  ANIMERA_SCALAR_REFERENCE = ${ANIMERA_SCALAR_REFERENCE}")
message(STATUS "  ANIMERA_SANITIZE         = ${ANIMERA_SANITIZE}")
message(STATUS "  ANIMERA_BENCHMARKS       = ${ANIMERA_BENCHMARKS}")
message(STATUS "  ANIMERA_WERROR           = ${ANIMERA_WERROR}")
message(STATUS "  ANIMERA_FUZZ             = ${ANIMERA_FUZZ}")
message(STATUS "  ANIMERA_FUZZ_COVERAGE    = ${ANIMERA_FUZZ_COVERAGE}")

set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_package(glm REQUIRED)
find_package(Threads REQUIRED)

# Warnings and sanitizers travel with every target through this interface library.
add_library(animera_flags INTERFACE)
target_compile_features(animera_flags INTERFACE cxx_std_20)
target_compile_options(animera_flags INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  -Wno-sign-conversion $<$<BOOL:${ANIMERA_WERROR}>:-Werror>)
# GCC 12 reports -Wrestrict for `"literal" + std::string` after inlining (GCC bug 105651), a false
# positive in libstdc++ itself; it is silenced for that compiler version only.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_GREATER_EQUAL 12
   AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(animera_flags INTERFACE -Wno-restrict)
endif()
if(ANIMERA_SANITIZE)
  target_compile_options(animera_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  target_link_options(animera_flags INTERFACE -fsanitize=address,undefined)
endif()

add_subdirectory(protocol)
add_subdirectory(src)
add_subdirectory(bench)  # always: `animera bench kernel` links the competing kernels

if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  enable_testing()
  add_subdirectory(tests)
endif()

# Fuzz targets, one per parser (docs/fuzzing.md). tests/fuzz sets the instrumentation on animera_flags,
# which every library links, so the whole build is instrumented.
if(ANIMERA_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
