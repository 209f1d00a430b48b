# SPDX-License-Identifier: MIT
# The animera command.
add_executable(animera
  main.cc
  args.cc
  retarget_setup.cc
  retarget_command.cc
  inspect_command.cc
  bench_command.cc
  serve_command.cc
  demo_command.cc
  play_command.cc
  record_command.cc
  replay_command.cc
  dump_command.cc
  keygen_command.cc
  view_command.cc
  server_flags.cc
)
target_compile_definitions(animera PRIVATE ANIMERA_VERSION="${PROJECT_VERSION}")
target_link_libraries(animera PRIVATE animera_server animera_viewer animera_tools animera_bench_kernels animera_bench_network animera_bench_timing)
# Where the quick start and the scripts find it.
set_target_properties(animera PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/src)
