# SPDX-License-Identifier: MIT
# Sony mocopi in: the phone app's skeleton definitions and frames.
animera_library(protocols/mocopi decoder.cc)
