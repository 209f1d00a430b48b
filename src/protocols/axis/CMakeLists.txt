# SPDX-License-Identifier: MIT
# Noitom Axis Neuron / Axis Studio in: the BVH broadcast, binary or text, split frames joined.
animera_library(protocols/axis decoder.cc assembler.cc binary_frame.cc text_frame.cc channels.cc frame.cc)
