# SPDX-License-Identifier: MIT
# The client library engines and tools link: senders (live sources) and subscribers.
add_library(animera_client STATIC transport.cc sender.cc session.cc subscriber.cc sampler.cc)
target_link_libraries(animera_client PUBLIC animera_protocols Threads::Threads)
