# SPDX-License-Identifier: MIT
# VMC over OSC: the decoder of performer apps' bundles and the encoder for VMC receivers, on rig's
# Unity humanoid.
animera_library(protocols/vmc humanoid.cc encoder.cc decoder.cc)
