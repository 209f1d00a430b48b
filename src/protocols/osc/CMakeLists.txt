# SPDX-License-Identifier: MIT
# OSC 1.0 messages and bundles, read and written in place.
animera_library(protocols/osc osc.cc)
