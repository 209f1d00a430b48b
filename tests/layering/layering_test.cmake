# SPDX-License-Identifier: MIT
# Script mode: the layering check (cmake/check_layering.cmake) against scratch trees. Each kind of wrong
# include is written alone into a tree of its own, and the check must fail naming the file and line; a
# tree of includes the table allows must pass.
#   cmake -DCHECKER=cmake/check_layering.cmake -DSCRATCH=<empty directory> -P layering_test.cmake
cmake_minimum_required(VERSION 3.20)
if(NOT CHECKER OR NOT SCRATCH)
  message(FATAL_ERROR "usage: cmake -DCHECKER=check_layering.cmake -DSCRATCH=<directory> -P layering_test.cmake")
endif()
file(REMOVE_RECURSE ${SCRATCH})
set(failures "")

# Writes FILE (a path in the tree) with one include per further argument.
function(write_file tree file)
  list(JOIN ARGN "\n" includes)
  file(WRITE ${tree}/${file} "// SPDX-License-Identifier: MIT\n${includes}\n")
endfunction()

function(run_checker tree out_result out_output)
  execute_process(COMMAND ${CMAKE_COMMAND} -DROOT=${tree} -P ${CHECKER}
    RESULT_VARIABLE result OUTPUT_VARIABLE output ERROR_VARIABLE output)
  set(${out_result} ${result} PARENT_SCOPE)
  set(${out_output} "${output}" PARENT_SCOPE)
endfunction()

# rejects(NAME FILE INCLUDE): a tree holding FILE with INCLUDE on its line 2 fails, naming FILE:2.
function(rejects name file include)
  set(tree ${SCRATCH}/${name})
  write_file(${tree} ${file} "${include}")
  write_file(${tree} bench/latency_bench.h)  # so that a bare "latency_bench.h" exists, but elsewhere
  run_checker(${tree} result output)
  string(REGEX REPLACE "[][.+*?^$()]" "\\\\\\0" pattern "${file}:2: ${include}")
  if(result EQUAL 0)
    string(APPEND failures "\n  ${name}: '${include}' in ${file} was accepted")
  elseif(NOT output MATCHES "${pattern}")
    string(APPEND failures "\n  ${name}: the check failed without naming ${file}:2: ${output}")
  else()
    message(STATUS "rejected, ${name}: ${file}: ${include}")
  endif()
  set(failures "${failures}" PARENT_SCOPE)
endfunction()

rejects(generated_header_in_engine src/engine/stream.cc [[#include "protocol/target_frame_generated.h"]])
rejects(flatbuffers_in_engine src/engine/stream.cc "#include <flatbuffers/flatbuffers.h>")
rejects(dot_dot_in_kernel src/kernel/table.cc [[#include "../server/server.h"]])
rejects(bare_include_of_another_folder src/rig/clip.cc [[#include "latency_bench.h"]])
rejects(server_in_engine src/engine/stream.cc [[#include "server/server.h"]])
rejects(protocol_in_engine src/engine/stream.cc [[#include "protocols/native/messages.h"]])
rejects(protocol_in_the_seams src/protocols/ingress.cc [[#include "protocols/vmc/decoder.h"]])
rejects(io_in_vmc src/protocols/vmc/decoder.cc [[#include "io/formats.h"]])
rejects(registry_in_engine src/engine/stream.cc [[#include "protocols/registry/output_formats.h"]])
rejects(protocol_in_the_shell src/server/sockets.cc [[#include "protocols/vmc/decoder.h"]])
rejects(io_in_client src/client/sender.cc [[#include "io/formats.h"]])
rejects(unknown_folder src/io/bvh.cc [[#include "shell/loop.h"]])
rejects(dot_dot_in_bench bench/kernel_bench.cc [[#include "../src/rig/skeleton.h"]])
rejects(flatbuffers_in_unlisted_bench bench/kernel_bench.cc "#include <flatbuffers/flatbuffers.h>")
rejects(dot_dot_in_tests tests/rig_test.cc [[#include "../src/rig/skeleton.h"]])
rejects(generated_header_in_tests tests/rig_test.cc [[#include "protocol/source_frame_generated.h"]])
rejects(unknown_folder_in_tests tests/rig_test.cc [[#include "shell/loop.h"]])

# A file in a folder the table does not know.
set(tree ${SCRATCH}/folder_without_row)
write_file(${tree} src/shell/loop.cc [[#include "base/result.h"]])
run_checker(${tree} result output)
if(result EQUAL 0 OR NOT output MATCHES "src/shell/loop\\.cc")
  string(APPEND failures "\n  folder_without_row: src/shell/loop.cc was accepted or not named")
endif()

# What the table allows: own folder, uses and their uses, the rows that see
# FlatBuffers and flatc's headers, the listed bench and tests files, bare includes of the own directory,
# tests' own sub-folders, other projects' headers.
set(tree ${SCRATCH}/clean)
write_file(${tree} src/engine/engine.h [[#include "protocols/ingress.h"]] [[#include "rig/skeleton.h"]]
  [[#include "base/result.h"]] "#include <vector>" "#include <sodium.h>")
write_file(${tree} src/engine/engine.cc [[#include "engine/engine.h"]] [[#include "kernel/retarget_job.h"]])
write_file(${tree} src/protocols/native/messages.h [[#include "protocol/target_frame_generated.h"]]
  "#include <flatbuffers/flatbuffers.h>" [[#include "protocols/egress.h"]])
write_file(${tree} src/protocols/registry/output_formats.cc [[#include "protocols/native/frame_encoder.h"]]
  [[#include "protocols/vmc/encoder.h"]])
write_file(${tree} src/protocols/vmc/decoder.cc [[#include "protocols/osc/osc.h"]] [[#include "rig/unity_humanoid.h"]])
write_file(${tree} src/client/sender.h "#include <flatbuffers/flatbuffers.h>"
  [[#include "protocols/native/messages.h"]] [[#include "protocols/shared_key/shared_key.h"]]
  [[#include "timing/delivery.h"]])
write_file(${tree} src/server/config.cc [[#include "io/formats.h"]] [[#include "protocols/registry/listeners.h"]])
write_file(${tree} src/cli/args.h)
write_file(${tree} src/cli/main.cc [[#include "args.h"]] [[#include "bench/latency_bench.h"]]
  [[#include "viewer/viewer.h"]])
write_file(${tree} bench/latency_bench.h [[#include "server/server.h"]])
write_file(${tree} bench/server_path.cc [[#include "latency_bench.h"]] "#include <flatbuffers/flatbuffers.h>")
write_file(${tree} tests/native_client.h "#include <flatbuffers/flatbuffers.h>"
  [[#include "protocols/native/messages.h"]])
write_file(${tree} tests/fuzz/fixtures.h [[#include "cli/args.h"]])
write_file(${tree} tests/fuzz/vmc_fuzz.cc [[#include "fuzz/fixtures.h"]] "#include <gtest/gtest.h>")
run_checker(${tree} result output)
if(NOT result EQUAL 0)
  string(APPEND failures "\n  clean: a tree of allowed includes failed: ${output}")
endif()

if(failures)
  message(FATAL_ERROR "layering check:${failures}")
endif()
message(STATUS "layering check: every wrong include rejected naming its file, the clean tree accepted")
