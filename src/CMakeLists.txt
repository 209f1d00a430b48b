# SPDX-License-Identifier: MIT

# The core: skeletons, joint maps, rig tables, the retarget kernel and the file formats.
# It has no dependency on any networking or event library.
add_library(animera_core STATIC
  math/axes.cc
  math/euler.cc
  rig/skeleton.cc
  rig/name_families.cc
  rig/joint_map.cc
  rig/rig_table.cc
  rig/rig_builder.cc
  kernel/isa.cc
  kernel/retarget_job.cc
  kernel/blocks_scalar.cc
  io/text_reader.cc
  io/bvh.cc
  io/skeleton_file.cc
  offline/retarget_clip.cc
)
target_include_directories(animera_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(animera_core PUBLIC glm::glm animera_flags)

# SIMD backends are compiled for their ISA in their own files and chosen at run time, so one binary
# runs on any x86-64. The scalar-reference build leaves them out entirely.
if(NOT ANIMERA_SCALAR_REFERENCE AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  target_sources(animera_core PRIVATE kernel/blocks_avx2.cc kernel/blocks_avx512.cc)
  set_source_files_properties(kernel/blocks_avx2.cc PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
  # GCC 12's avx512fintrin.h builds results from deliberately undefined vectors, which
  # -Wmaybe-uninitialized misreads; the warning is silenced for this file only.
  set_source_files_properties(kernel/blocks_avx512.cc PROPERTIES
    COMPILE_OPTIONS "-mavx512f;-mavx512vl;-mavx512dq;-mfma;-Wno-maybe-uninitialized")
  target_compile_definitions(animera_core PUBLIC ANIMERA_HAVE_X86_SIMD=1)
endif()
if(ANIMERA_SCALAR_REFERENCE)
  target_compile_definitions(animera_core PUBLIC ANIMERA_SCALAR_REFERENCE=1)
endif()

# The wire protocol: verifying, reading and building the FlatBuffers messages. No sockets here.
add_library(animera_wire STATIC
  wire/drop_reason.cc
  wire/messages.cc
  wire/sequence.cc
)
target_link_libraries(animera_wire PUBLIC animera_core animera_protocol)

add_executable(animera
  cli/main.cc
  cli/args.cc
  cli/rig_setup.cc
  cli/retarget_command.cc
  cli/inspect_command.cc
  cli/bench_command.cc
  cli/serve_command.cc
  cli/demo_command.cc
  cli/play_command.cc
  cli/record_command.cc
  cli/replay_command.cc
  cli/dump_command.cc
)
target_link_libraries(animera PRIVATE animera_core animera_server animera_client animera_tools animera_bench_kernels
  animera_bench_network)

# The server's logic without sockets or an event loop (sequence tracking, configuration, the engine),
# tested on its own; the built-in rigs are compiled in from src/server/rigs.
set(builtin_rigs ${CMAKE_CURRENT_SOURCE_DIR}/server/rigs/humanik.skel ${CMAKE_CURRENT_SOURCE_DIR}/server/rigs/ipi.bvh
    ${CMAKE_CURRENT_SOURCE_DIR}/server/rigs/cmu.bvh)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/embedded_rigs.cc
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/embedded_rigs.cc "-DFILES=${builtin_rigs}"
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  DEPENDS ${builtin_rigs} ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  COMMENT "embedding built-in rigs"
  VERBATIM)
add_library(animera_server_logic STATIC
  server/config.cc
  server/engine.cc
  ${CMAKE_CURRENT_BINARY_DIR}/embedded_rigs.cc
)
target_link_libraries(animera_server_logic PUBLIC animera_core animera_wire animera_net)

# UDP sockets with batched system calls (recvmmsg / sendmmsg): plain POSIX, no event library.
add_library(animera_net STATIC net/endpoint.cc net/udp_socket.cc)
target_link_libraries(animera_net PUBLIC animera_core)

# The server shell: the engine on a libuv event loop.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBUV REQUIRED IMPORTED_TARGET libuv)
add_library(animera_server STATIC server/server.cc)
target_link_libraries(animera_server PUBLIC animera_server_logic PkgConfig::LIBUV)

# The client library engines and tools link: senders (live sources) and subscribers.
add_library(animera_client STATIC client/transport.cc client/sender.cc client/subscriber.cc)
target_link_libraries(animera_client PUBLIC animera_net animera_wire Threads::Threads)

# The tools around the server: the BVH player, the recording format, recorder, replay and dump.
add_library(animera_tools STATIC
  tools/pacer.cc
  tools/recording.cc
  tools/player.cc
  tools/recorder.cc
  tools/replayer.cc
  tools/dump.cc
)
target_link_libraries(animera_tools PUBLIC animera_client animera_net animera_wire animera_core)
