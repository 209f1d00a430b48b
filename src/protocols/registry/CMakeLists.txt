# SPDX-License-Identifier: MIT
# The registries: one row per ingress protocol (listeners.cc) and per output format (output_formats.cc),
# which the shell and the command line read.
animera_library(protocols/registry listeners.cc output_formats.cc)
