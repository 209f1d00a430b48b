# SPDX-License-Identifier: MIT
# The tools around the server: the player, the recording format, recorder, replay and dump.
add_library(animera_tools STATIC pacer.cc recording.cc player.cc recorder.cc replayer.cc replay_sessions.cc dump.cc)
target_link_libraries(animera_tools PUBLIC animera_client)
