# SPDX-License-Identifier: MIT
# OptiTrack NatNet in: Motive's server info, model definitions and frames, and the client's conversation.
animera_library(protocols/natnet wire.cc messages.cc model_definitions.cc frame.cc actor.cc conversation.cc decoder.cc)
