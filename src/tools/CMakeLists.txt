# SPDX-License-Identifier: MIT
# The tools around the server: the player, the recording format, recorder, replay and dump.
animera_library(tools pacer.cc playhead.cc recorded_clip.cc recording.cc recording_writer.cc player.cc recorder.cc replayer.cc replay_sessions.cc dump.cc listing_text.cc dds_listen.cc)
