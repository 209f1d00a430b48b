# SPDX-License-Identifier: MIT
cmake_minimum_required(VERSION 3.20)
project(AnimeraMera VERSION 0.4.0 LANGUAGES CXX C)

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
# positive in libstdc++ itself; and -Warray-bounds and -Wstringop-overflow/-overread inside libstdc++'s
# std::string copies whenever those headers come through a precompiled header (cmake/pch.cmake), which
# keeps them from being treated as system headers (GCC bugs 105329, 105545). They are silenced for that
# compiler version only; AddressSanitizer (tools/dev.sh sanitize) checks the bounds at run time instead.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_GREATER_EQUAL 12
   AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(animera_flags INTERFACE -Wno-restrict -Wno-array-bounds -Wno-stringop-overflow -Wno-stringop-overread)
endif()
if(ANIMERA_SANITIZE)
  target_compile_options(animera_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  target_link_options(animera_flags INTERFACE -fsanitize=address,undefined)
endif()

# One library per folder of cmake/architecture.cmake, each linked to and seeing only what its row uses
# (cmake/walls.cmake); bench/ is one of them, always built: `animera bench kernel` links the competing
# kernels.
include(cmake/walls.cmake)
add_subdirectory(protocol)
animera_add_folders()

# The table is checked on every build: an include it does not allow, in src/, bench/ or tests/, fails
# the build (cmake/check_layering.cmake), as does the `layering` test.
file(GLOB_RECURSE animera_checked_files CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/src/*.h ${PROJECT_SOURCE_DIR}/src/*.cc ${PROJECT_SOURCE_DIR}/bench/*.h
  ${PROJECT_SOURCE_DIR}/bench/*.cc ${PROJECT_SOURCE_DIR}/tests/*.h ${PROJECT_SOURCE_DIR}/tests/*.cc)
add_custom_command(
  OUTPUT ${PROJECT_BINARY_DIR}/layering.ok
  COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P ${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake
  COMMAND ${CMAKE_COMMAND} -E touch ${PROJECT_BINARY_DIR}/layering.ok
  DEPENDS ${animera_checked_files} ${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake
          ${PROJECT_SOURCE_DIR}/cmake/folders.cmake ${PROJECT_SOURCE_DIR}/cmake/architecture.cmake
  COMMENT "checking includes against cmake/architecture.cmake"
  VERBATIM)
add_custom_target(animera_layering ALL DEPENDS ${PROJECT_BINARY_DIR}/layering.ok)

if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  enable_testing()
  add_subdirectory(tests)
endif()

# Fuzz targets, one per parser (docs/fuzzing.md). tests/fuzz sets the instrumentation on animera_flags,
# which every library links, so the whole build is instrumented.
if(ANIMERA_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# Every library links only what its row names (after all targets, the tests' among them, are defined).
animera_check_links()
