# SPDX-License-Identifier: MIT
# UDP sockets with batched system calls (recvmmsg / sendmmsg): plain POSIX, no event library.
animera_library(net address_range.cc endpoint.cc udp_socket.cc)
