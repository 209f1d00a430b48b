# SPDX-License-Identifier: MIT
# The client library engines and tools link: senders (live sources) and subscribers. It links no
# character file format (tests/client_closure.cmake checks its link line).
animera_library(client transport.cc sender.cc session.cc subscriber.cc sampler.cc dds_reader.cc)
target_link_libraries(animera_client PUBLIC Threads::Threads)
