# SPDX-License-Identifier: MIT
# The seams every protocol sits behind (ingress.h, egress.h, control.h, datagram.h, drop reasons, the
# sequence rule, the bounded table of senders a decoder follows); the protocols themselves are folders
# of their own (native/, osc/, vmc/, shared_key/...), and the registry of their rows is registry/. No
# sockets here.
animera_library(protocols drop_reason.cc sequence.cc ingress.cc source_slots.cc)
