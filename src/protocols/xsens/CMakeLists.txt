# SPDX-License-Identifier: MIT
# Xsens MVN in: the network streamer's header and bytes, a split sample put back together, pose items
# into joints, the datagrams that describe a character, its skeleton, and the decoder over them.
animera_library(protocols/xsens wire.cc sample.cc pose.cc character_info.cc model.cc decoder.cc)
