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
)
target_link_libraries(animera_wire PUBLIC animera_core animera_protocol)

add_executable(animera
  cli/main.cc
  cli/args.cc
  cli/rig_setup.cc
  cli/retarget_command.cc
  cli/inspect_command.cc
  cli/bench_command.cc
)
target_link_libraries(animera PRIVATE animera_core animera_bench_kernels)
