#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Checks what two render nodes recorded from one multicast group (`animera dump --csv` of each), against
# the offline retarget of the same capture and against the server's interface counters; prints the
# figures and exits 1 naming the first check that fails.
# Usage: check_multicast.py NODE1.csv NODE2.csv OFFLINE.csv LATE.csv LATE_START_NS PLAYED SENT TX_PACKETS
#        TX_FRAGMENTS DESCRIPTIONS DESCRIPTION_BYTES FRAGMENTS REASSEMBLED REASSEMBLY_FAILS Ip4|Ip6
# (PLAYED: frames the source sent; SENT: frames the server sent to the group, from its summary;
# TX_FRAGMENTS: of TX_PACKETS, the IP fragments; DESCRIPTIONS: OutputDescriptions node1 recorded, of DESCRIPTION_BYTES each; FRAGMENTS: IP fragments the
# server made, REASSEMBLED and REASSEMBLY_FAILS: datagrams node1's IP stack reassembled or failed to.)
import os
import sys

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(__file__))
import checks  # noqa: E402
from checks import fail  # noqa: E402

node1, node2, offline, late = sys.argv[1:5]
late_start, played, frames, tx_packets, tx_fragments, descriptions, description_bytes, fragments, reassembled, \
    reassembly_fails = (int(v) for v in sys.argv[5:15])
ip = sys.argv[15]


def frames_of(path):
    """sequence -> rows (every column but `frame` and arrival_ns), sequence -> first arrival, -> first joint."""
    rows, first = checks.frames_of(path, ("frame", "arrival_ns"))
    return rows, {s: int(r["arrival_ns"]) for s, r in first.items()}, {s: r["joint"] for s, r in first.items()}


print(f"server: {frames} of the {played} frames played sent to the group")
if frames < 0.9 * played:
    fail("the server sent under 90 % of the frames played")
a, _, names_a = frames_of(node1)
b, _, _ = frames_of(node2)
for name, got in (("node1", a), ("node2", b)):
    share = len(got) / frames
    print(f"{name}: {len(got)} of {frames} frames ({100 * share:.1f} %)")
    if share < 0.99:
        fail(f"{name} received under 99 % of the frames")
both = sorted(set(a) & set(b))
differ = [s for s in both if a[s] != b[s]]
print(f"frames both nodes received: {len(both)}, differing in any field: {len(differ)}")
if differ:
    fail(f"sequence {differ[0]} differs between the nodes")
if any(n.startswith("#") for n in names_a.values()):
    fail("node1 has frames no description named")

worst = checks.worst_against_offline({s: [[float(v) for v in row[1:5]] for row in rows] for s, rows in a.items()}, offline)
print(f"largest angle from the offline retarget: {worst:.2e} rad")
if worst > 1e-4:
    fail("a joint differs from the offline retarget by more than 1e-4 rad")

_, late_arrival, late_names = frames_of(late)
named = [late_arrival[s] for s in late_arrival if not late_names[s].startswith("#")]
if not named:
    fail("the late joiner decoded no frame")
# Timed from its first datagram, which shows it has joined: how long a process takes to start on a
# loaded machine is not the protocol's.
joined = min(late_arrival.values())
took = (min(named) - joined) / 1e9
print(f"late joiner: first datagram {(joined - late_start) / 1e9:.3f} s after it was started, "
      f"first decoded frame {took:.3f} s after that")
if took > 1.0:
    fail("the late joiner took over 1 s from joining to decode a frame")

# One datagram per frame, not one per node; besides them a description every 250 ms (in fragments,
# counted apart: a loaded machine that plays slower sends more of them).
print(f"server eth0 tx_packets during the run: {tx_packets}, of which {tx_fragments} IP fragments, for {len(a)} frames to two nodes")
if tx_packets - tx_fragments < frames or tx_packets - tx_fragments > 1.05 * frames + 40:
    fail("the server sent other than one datagram per frame")
# The description is one UDP datagram, larger than the 1500-byte link's payload (1472 bytes after IPv4's
# and UDP's headers, 1452 after IPv6's): the server's IP stack sends it in fragments, the nodes' put it
# together. The frames fit and are never fragmented.
payload = 1452 if ip == "Ip6" else 1472
print(f"descriptions: node1 recorded {descriptions} of {description_bytes} bytes ({payload} fit a frame); server made "
      f"{fragments} IP fragments, node1 reassembled {reassembled} datagrams ({reassembly_fails} failed)")
if descriptions == 0:
    fail("node1 recorded no description")
if description_bytes > payload:
    if fragments < 2 * descriptions or reassembled < descriptions or reassembly_fails:
        fail("a description larger than the link's frames did not go as fragments node1 reassembled")
elif fragments:
    fail("the server fragmented datagrams that fit the link's frames")
print("ok")
