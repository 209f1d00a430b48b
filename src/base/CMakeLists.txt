# SPDX-License-Identifier: MIT
# Results and errors, aligned storage, latency histograms, the text reader every text format uses.
add_library(animera_base STATIC text_reader.cc)
target_include_directories(animera_base PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(animera_base PUBLIC animera_flags)
