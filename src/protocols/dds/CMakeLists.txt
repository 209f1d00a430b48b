# SPDX-License-Identifier: MIT
# The DDS output (Eclipse Cyclone DDS): the pose records the encoder writes, the topic and its QoS, and
# the publisher thread each `destination dds` line gets.
animera_library(protocols/dds encoder.cc topic.cc publisher.cc)
target_link_libraries(animera_protocols_dds PUBLIC Threads::Threads)
