# SPDX-License-Identifier: MIT
# UDP sockets with batched system calls (recvmmsg / sendmmsg): plain POSIX, no event library.
add_library(animera_net STATIC address_range.cc endpoint.cc udp_socket.cc)
target_link_libraries(animera_net PUBLIC animera_base)
