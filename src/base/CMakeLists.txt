# SPDX-License-Identifier: MIT
# Results and errors, aligned storage, latency histograms, the text reader every text format uses.
animera_library(base text_reader.cc)
