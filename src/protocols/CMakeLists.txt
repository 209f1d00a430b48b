# SPDX-License-Identifier: MIT
# The seams every protocol sits behind (ingress.h, egress.h, control.h, datagram.h, drop reasons, the
# sequence rule); the protocols themselves are folders of their own (native/, osc/, vmc/, shared_key/).
# No sockets here.
animera_library(protocols drop_reason.cc sequence.cc ingress.cc)

# The encoder registry (egress.h's MakeEncoder over native and vmc), until it moves to a folder of its
# own (cmake/architecture.cmake).
animera_library(protocols/registry egress.cc)
