# SPDX-License-Identifier: MIT
# The animera command.
animera_library(cli PROGRAM animera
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
  dds_listen_command.cc
  keygen_command.cc
  view_command.cc
  view_group.cc
  view_targets.cc
  server_flags.cc
)
target_compile_definitions(animera PRIVATE ANIMERA_VERSION="${PROJECT_VERSION}")
# Where the quick start and the scripts find it.
set_target_properties(animera PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/src)
