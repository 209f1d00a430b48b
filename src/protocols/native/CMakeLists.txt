# SPDX-License-Identifier: MIT
# Our own protocol: the FlatBuffers messages of protocol/ (its generated headers), their decoder and the
# target-frame encoder.
animera_library(protocols/native messages.cc decoder.cc frame_encoder.cc output_description.cc)
